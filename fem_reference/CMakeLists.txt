# The deal.II explicit FEM reference (formulation.md §4). deal.II headers stay inside this
# directory: the public header include/fem/fem_reference.hpp is deal.II-free, so the tests and
# the benchmark compile quickly; the two heavy translation units are src/elastic_operator.cpp
# (matrix-free kernels, degree 1..6, and the own kernel's tables) and src/fem_solver.cpp (mesh,
# DoFs, sampling, time loop). src/cell_kernel.cpp, the own cell-batched kernel, has no deal.II in it.
find_package(deal.II 9.4 QUIET HINTS /usr/share/cmake/deal.II /usr/lib/x86_64-linux-gnu/cmake/deal.II)
if(NOT deal.II_FOUND)
  wave_missing("deal.II 9.4" "libdeal.ii-dev")
endif()

add_library(fem_reference STATIC src/elastic_operator.cpp src/cell_kernel.cpp src/fem_solver.cpp)
target_include_directories(fem_reference PUBLIC include)
# Release deal.II (libdeal.ii.so, -O2), never the -O0 debug library: the target properties that
# DEAL_II_SETUP_TARGET would set, chosen explicitly for every build type.
target_include_directories(fem_reference SYSTEM PRIVATE ${DEAL_II_INCLUDE_DIRS})
target_compile_definitions(fem_reference PRIVATE ${DEAL_II_USER_DEFINITIONS} ${DEAL_II_USER_DEFINITIONS_RELEASE})
target_link_libraries(fem_reference
  PUBLIC wave::common
  PRIVATE ${DEAL_II_LIBRARIES_RELEASE} wave::hdf5 MPI::MPI_CXX wave::warnings)

add_executable(fem_solver src/main.cpp)
target_link_libraries(fem_solver PRIVATE fem_reference wave::common wave::warnings)

if(WAVE_WITH_BENCHMARKS)
  add_executable(bench_fem bench/bench_fem.cpp)
  target_link_libraries(bench_fem PRIVATE fem_reference wave::common benchmark::benchmark
                        wave::warnings)
endif()
if(TARGET bench_fem)
  target_compile_definitions(bench_fem PRIVATE WAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
target_link_libraries(fem_solver PRIVATE CLI11::CLI11 OpenMP::OpenMP_CXX)
