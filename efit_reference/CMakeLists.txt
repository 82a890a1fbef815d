# EFIT reference solver (formulation.md §3): kernels + solver library, the executable, the benchmark.
add_library(efit_lib STATIC src/kernels.cpp src/solver.cpp)
add_library(efit::lib ALIAS efit_lib)
target_include_directories(efit_lib PUBLIC include)
target_link_libraries(efit_lib PUBLIC wave::common PRIVATE wave::warnings)

add_executable(efit_solver src/main.cpp)
target_link_libraries(efit_solver PRIVATE efit_lib wave::warnings)

if(WAVE_WITH_BENCHMARKS)
  add_executable(bench_efit bench/bench_efit.cpp)
  target_link_libraries(bench_efit PRIVATE efit_lib benchmark::benchmark wave::warnings)
endif()
