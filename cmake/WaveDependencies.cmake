# Every dependency of the suite, each with the Debian package that provides it: a missing one
# stops configure with the apt-get line to run (`./suite` installs them all by itself).

macro(wave_missing what package)
  message(FATAL_ERROR "${what} not found: install it with `apt-get install ${package}` "
                      "(or run ./suite, which installs every missing package)")
endmacro()

find_package(OpenMP)
if(NOT OpenMP_CXX_FOUND)
  wave_missing("OpenMP" "libgomp1 (comes with g++)")
endif()

find_package(Eigen3 3.3 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  wave_missing("Eigen3" "libeigen3-dev")
endif()

find_package(tomlplusplus CONFIG QUIET)
if(NOT tomlplusplus_FOUND)
  wave_missing("toml++" "libtomlplusplus-dev")
endif()

find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  wave_missing("CLI11" "libcli11-dev")
endif()

find_package(MPI COMPONENTS C CXX QUIET)
if(NOT MPI_FOUND)
  wave_missing("MPI" "libopenmpi-dev openmpi-bin")
endif()

# One HDF5 for the whole project: the OpenMPI build, which Debian's deal.II links. Mixing it with
# the serial libhdf5 would load two HDF5 libraries into one binary.
find_path(WAVE_HDF5_INCLUDE_DIR hdf5.h PATHS /usr/include/hdf5/openmpi NO_DEFAULT_PATH)
find_library(WAVE_HDF5_LIBRARY NAMES hdf5_openmpi)
if(NOT WAVE_HDF5_INCLUDE_DIR OR NOT WAVE_HDF5_LIBRARY)
  wave_missing("HDF5 (OpenMPI build)" "libhdf5-openmpi-dev")
endif()
add_library(wave_hdf5 INTERFACE)
target_include_directories(wave_hdf5 SYSTEM INTERFACE ${WAVE_HDF5_INCLUDE_DIR})
target_link_libraries(wave_hdf5 INTERFACE ${WAVE_HDF5_LIBRARY} MPI::MPI_C)
add_library(wave::hdf5 ALIAS wave_hdf5)

find_package(GTest CONFIG QUIET)
if(NOT GTest_FOUND)
  wave_missing("GoogleTest" "libgtest-dev libgmock-dev")
endif()

if(WAVE_WITH_BENCHMARKS)
  find_package(benchmark CONFIG QUIET)
  if(NOT benchmark_FOUND)
    wave_missing("Google Benchmark" "libbenchmark-dev")
  endif()
endif()
