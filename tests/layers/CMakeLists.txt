# The layer rule (check_layers.py defines the order): no include, link or source-path edge from a
# lower layer to a higher one, dds/ and client/ without models/. The self-test plants one
# violation of each kind in a miniature tree and expects each reported.
find_program(RELOC_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RELOC_SYSTEM_PYTHON)
  return()
endif()
add_test(NAME layers_test
  COMMAND ${RELOC_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --root ${CMAKE_SOURCE_DIR})
add_test(NAME layers_self_test COMMAND ${RELOC_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test)
set_tests_properties(layers_test layers_self_test PROPERTIES LABELS fast TIMEOUT 60
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
