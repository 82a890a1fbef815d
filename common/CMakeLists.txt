# version.hpp is rewritten at every build when `git describe` changes (cmake/WaveVersion.cmake).
add_custom_target(wave_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUTPUT=${CMAKE_BINARY_DIR}/generated/wave/version.hpp
          -DFALLBACK=${PROJECT_VERSION}-unknown -P ${CMAKE_SOURCE_DIR}/cmake/WaveVersion.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/wave/version.hpp
  COMMENT "version.hpp from git describe")

# The standard attributes of a results file are data (standard_attributes.tsv, which the harness
# reads too); the writer's list is generated from it at configure time.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/standard_attributes.tsv)
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/standard_attributes.tsv wave_attribute_lines REGEX "^[a-z_]+\t")
set(WAVE_STANDARD_ATTRIBUTES "")
foreach(line IN LISTS wave_attribute_lines)
  string(REGEX MATCH "^([a-z_]+)\t(float|int|str)\t(contract|standard)\t([^\t]+)\t(.*)$" ok "${line}")
  if(NOT ok)
    message(FATAL_ERROR "common/standard_attributes.tsv: malformed line: ${line}")
  endif()
  string(REPLACE "\"" "\\\"" meaning "${CMAKE_MATCH_5}")
  string(APPEND WAVE_STANDARD_ATTRIBUTES "    {\"${CMAKE_MATCH_1}\", \"${CMAKE_MATCH_2}\", \"${CMAKE_MATCH_3}\", "
                                         "\"${CMAKE_MATCH_4}\", \"${meaning}\"},\n")
endforeach()
configure_file(standard_attributes.hpp.in ${CMAKE_BINARY_DIR}/generated/wave/standard_attributes.hpp @ONLY)

add_library(wave_common STATIC
  src/scene.cpp src/material.cpp src/time_function.cpp src/results.cpp src/progress.cpp
  src/stable_dt.cpp src/sampling.cpp src/monitor.cpp src/cli.cpp src/bandwidth.cpp
  src/time_loop.cpp src/checkpoint.cpp)
add_library(wave::common ALIAS wave_common)
target_include_directories(wave_common PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(wave_common
  PUBLIC OpenMP::OpenMP_CXX
  PRIVATE tomlplusplus::tomlplusplus CLI11::CLI11 wave::hdf5 wave::warnings)
set_target_properties(wave_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_dependencies(wave_common wave_version)
