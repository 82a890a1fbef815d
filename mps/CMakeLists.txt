# The MPS solver (formulation.md §2): a library with the kernels, model and solver class, the
# mps_solver executable, and the bench_mps benchmark.
add_library(mps_core STATIC src/kernels.cpp src/seed_kernels.cpp src/variational_kernels.cpp
            src/lsmps_kernels.cpp src/composite_kernels.cpp src/face_volumes.cpp src/model.cpp src/solver.cpp src/fourier.cpp
            src/plane_wave.cpp src/patch_edge.cpp)
target_include_directories(mps_core PUBLIC include)
target_link_libraries(mps_core PUBLIC wave::common OpenMP::OpenMP_CXX PRIVATE Eigen3::Eigen wave::warnings
                      wave::native)

add_executable(mps_solver src/main.cpp)
target_link_libraries(mps_solver PRIVATE mps_core CLI11::CLI11 wave::warnings)

add_executable(mps_fourier src/fourier_main.cpp)
target_link_libraries(mps_fourier PRIVATE mps_core CLI11::CLI11 wave::warnings)

add_executable(mps_plane_wave tools/plane_wave_offset.cpp)
target_link_libraries(mps_plane_wave PRIVATE mps_core wave::warnings)

if(WAVE_WITH_BENCHMARKS)
  add_executable(bench_mps bench/bench_mps.cpp)
  target_link_libraries(bench_mps PRIVATE mps_core benchmark::benchmark wave::warnings)
endif()

# sqrt without errno (nothing here reads errno) lets the rotation pass's row loop vectorise.
set_source_files_properties(src/kernels.cpp src/seed_kernels.cpp src/variational_kernels.cpp src/lsmps_kernels.cpp
                            PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# The update's clones (kernels.cpp symplectic_euler_range) must round as the baseline update does:
# no FMA contraction there.
set_source_files_properties(src/kernels.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")
