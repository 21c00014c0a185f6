# The Python API (python/) under pytest: the build's `reloc` package and programs, one ctest test
# per file group (each pytest run makes its own fixtures under pytest's tmp dir).
if(NOT TARGET reloc_python)  # RELOC_BUILD_PYTHON=OFF
  return()
endif()

function(reloc_add_pytest name)
  cmake_parse_arguments(A "" "TIMEOUT" "FILES;LABELS" ${ARGN})
  list(TRANSFORM A_FILES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
  # -p no:cacheprovider and PYTHONDONTWRITEBYTECODE: nothing written into the source tree.
  add_test(NAME ${name} COMMAND ${RELOC_PYTHON_EXECUTABLE} -m pytest -p no:cacheprovider -q -rs ${A_FILES}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT}
    ENVIRONMENT
    "PYTHONPATH=${RELOC_PYTHON_DIR};RELOC_BUILD_DIR=${CMAKE_BINARY_DIR};OMP_WAIT_POLICY=PASSIVE;PYTHONDONTWRITEBYTECODE=1")
endfunction()

reloc_add_pytest(python_api FILES test_readers.py test_localizer.py LABELS fast TIMEOUT 300)
reloc_add_pytest(python_client FILES test_client.py LABELS fast TIMEOUT 300)
# Trains the tiny profile (minutes): test_trainer_learns' job, checked from Python.
reloc_add_pytest(python_trained FILES test_trained.py LABELS "slow;nosanitize" TIMEOUT 900)
