# version.hpp is rewritten at every build when `git describe` changes (cmake/WaveVersion.cmake).
add_custom_target(wave_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUTPUT=${CMAKE_BINARY_DIR}/generated/wave/version.hpp
          -DFALLBACK=${PROJECT_VERSION}-unknown -P ${CMAKE_SOURCE_DIR}/cmake/WaveVersion.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/wave/version.hpp
  COMMENT "version.hpp from git describe")

add_library(wave_common STATIC
  src/scene.cpp src/material.cpp src/time_function.cpp src/results.cpp src/progress.cpp
  src/stable_dt.cpp src/sampling.cpp src/monitor.cpp src/cli.cpp src/bandwidth.cpp)
add_library(wave::common ALIAS wave_common)
target_include_directories(wave_common PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(wave_common
  PUBLIC OpenMP::OpenMP_CXX
  PRIVATE tomlplusplus::tomlplusplus CLI11::CLI11 wave::hdf5 wave::warnings)
set_target_properties(wave_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_dependencies(wave_common wave_version)
