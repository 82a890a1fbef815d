cmake_minimum_required(VERSION 3.20)
project(wave_suite VERSION 0.1 LANGUAGES C CXX)

# Release by default: Debian's deal.II otherwise selects its -O0 debug library.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Portable by default; -march=native only where a benchmark shows it helps (README).
option(WAVE_NATIVE "Compile the solver kernels with -march=native" OFF)
option(WAVE_WITH_FEM "Build the deal.II FEM reference (fem_reference/)" ON)
option(WAVE_WITH_BENCHMARKS "Build the Google Benchmark kernels" ON)

# The gold linker (binutils, beside GNU ld) where the compiler takes it: GNU ld spends 37 s on
# each executable that links deal.II (its 200 libraries' symbol tables), gold 2 s (docs/performance.md).
option(WAVE_GOLD_LINKER "Link with -fuse-ld=gold when the toolchain has it" ON)
if(WAVE_GOLD_LINKER)
  include(CheckLinkerFlag)
  check_linker_flag(CXX "-fuse-ld=gold" WAVE_HAVE_GOLD)
  if(WAVE_HAVE_GOLD)
    add_link_options(-fuse-ld=gold)
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(WaveDependencies)

add_library(wave_warnings INTERFACE)
target_compile_options(wave_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-unknown-pragmas)
add_library(wave::warnings ALIAS wave_warnings)

add_library(wave_native INTERFACE)
if(WAVE_NATIVE)
  target_compile_options(wave_native INTERFACE -march=native)
endif()
add_library(wave::native ALIAS wave_native)

add_subdirectory(common)
foreach(solver efit_reference mps fem_reference)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${solver}/CMakeLists.txt)
    if(solver STREQUAL "fem_reference" AND NOT WAVE_WITH_FEM)
      continue()
    endif()
    add_subdirectory(${solver})
  endif()
endforeach()

enable_testing()
add_subdirectory(tests)
