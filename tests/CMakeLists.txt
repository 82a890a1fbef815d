# GoogleTest suites. Each test names its tier by the constants of tiers.hpp (the same numbers as
# verification/analysis/tiers.py): kernel identities (1e-12), regression against stored results (1e-10),
# cross-method / analytic agreement (1e-2).
include(GoogleTest)

# wave_add_gtest(NAME SOURCES src... LIBS lib... [LABELS slow]): one test executable, its tests
# discovered by ctest. `./suite test` (and so CI) runs `ctest -LE slow`; label long runs "slow".
function(wave_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main wave::warnings)
  target_compile_definitions(${name} PRIVATE
    WAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" WAVE_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                         PROPERTIES LABELS "${T_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  endif()
endfunction()

wave_add_gtest(test_common
  SOURCES test_material.cpp test_time_function.cpp test_stable_dt.cpp test_scene.cpp
          test_results.cpp test_monitor.cpp test_time_loop.cpp test_checkpoint.cpp
  LIBS wave::common wave::hdf5)

# A tiny solver driven through the real front end, so the bad-input tests run the real
# command line without needing any of the three solvers.
add_executable(wave_frontend_probe frontend_probe.cpp)
target_link_libraries(wave_frontend_probe PRIVATE wave::common wave::warnings)
add_dependencies(test_common wave_frontend_probe)

foreach(solver efit mps fem)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${solver}/CMakeLists.txt AND TARGET ${solver}_solver)
    add_subdirectory(${solver})
  endif()
endforeach()

# The scene parser under libFuzzer (clang + libclang-rt-14-dev; ./suite test installs them).
find_program(WAVE_CLANGXX NAMES clang++-14 clang++)
if(WAVE_CLANGXX)
  add_test(NAME fuzz.scene_parser
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${WAVE_CLANGXX}
                   ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz 6)
  set_tests_properties(fuzz.scene_parser PROPERTIES TIMEOUT 600 LABELS fuzz)
  # The slow tier's run: 1 000 000 inputs (-runs; fails if 1500 s pass first), its own work dir.
  add_test(NAME fuzz.scene_parser_1M
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${WAVE_CLANGXX}
                   ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz_1M 1500 1000000)
  set_tests_properties(fuzz.scene_parser_1M PROPERTIES TIMEOUT 1800 LABELS "fuzz;slow")
else()
  message(WARNING "clang++ not found: the scene-parser fuzz test is not registered (apt-get install clang libclang-rt-14-dev)")
endif()
