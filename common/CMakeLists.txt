configure_file(version.hpp.in ${CMAKE_BINARY_DIR}/generated/wave/version.hpp @ONLY)

add_library(wave_common STATIC
  src/scene.cpp src/material.cpp src/time_function.cpp src/results.cpp src/progress.cpp
  src/stable_dt.cpp src/sampling.cpp src/monitor.cpp src/cli.cpp src/bandwidth.cpp)
add_library(wave::common ALIAS wave_common)
target_include_directories(wave_common PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(wave_common
  PUBLIC OpenMP::OpenMP_CXX
  PRIVATE tomlplusplus::tomlplusplus CLI11::CLI11 wave::hdf5 wave::warnings)
set_target_properties(wave_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
