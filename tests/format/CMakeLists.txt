# Every tracked C++ source follows the tree's .clang-format (scripts/check-format names the files
# that do not). clang-format comes from scripts/install-deps (Debian's clang-format, version 14).
add_test(NAME format_test COMMAND ${CMAKE_SOURCE_DIR}/scripts/check-format)
set_tests_properties(format_test PROPERTIES LABELS fast TIMEOUT 120)
