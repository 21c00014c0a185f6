# One gtest executable per area; each area folder (tests/<area>/CMakeLists.txt) calls reloc_add_gtest.
# Labels: "fast" (default), "slow" (minutes; still in CI), "nosanitize" (left out of the ASan/UBSan job).
set(RELOC_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "the shared real scans")

# A ctest entry running a test executable: ARGS (e.g. a --gtest_filter), SKIP_RETURN_CODE (the
# exit code ctest reports as skipped, for tests that cannot run on this machine).
function(reloc_add_gtest_run name)
  cmake_parse_arguments(A "" "EXECUTABLE;TIMEOUT;SKIP_RETURN_CODE" "ARGS;LABELS" ${ARGN})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  if(RELOC_SANITIZE)
    math(EXPR A_TIMEOUT "${A_TIMEOUT} * 4")  # ASan/UBSan at -O1: training tests run ~3x longer
  endif()
  if(NOT A_LABELS)
    set(A_LABELS fast)
  endif()
  add_test(NAME ${name} COMMAND ${A_EXECUTABLE} ${A_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT}
    # Passive OpenMP waits: ctest -j2 runs two multi-threaded tests on 2 cores, where spinning
    # barriers starve the other process (measured: 62 % of stage-2 time in libgomp spin).
    ENVIRONMENT "RELOC_SHARED_DATA=${RELOC_SHARED_DATA};RELOC_BUILD_DIR=${CMAKE_BINARY_DIR};RELOC_SOURCE_DIR=${CMAKE_SOURCE_DIR};OMP_WAIT_POLICY=PASSIVE")
  if(A_SKIP_RETURN_CODE)
    set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE ${A_SKIP_RETURN_CODE})
  endif()
endfunction()

# A gtest executable and its ctest entry (ARGS, SKIP_RETURN_CODE: as reloc_add_gtest_run).
function(reloc_add_gtest name)
  cmake_parse_arguments(A "" "TIMEOUT;SKIP_RETURN_CODE" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${A_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
  reloc_set_warnings(${name})
  reloc_add_gtest_run(${name} EXECUTABLE ${name} ARGS ${A_ARGS} LABELS ${A_LABELS} TIMEOUT ${A_TIMEOUT}
    SKIP_RETURN_CODE ${A_SKIP_RETURN_CODE})
endfunction()

file(GLOB _areas RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(_f ${_areas})
  get_filename_component(_dir ${_f} DIRECTORY)
  add_subdirectory(${_dir})
endforeach()
