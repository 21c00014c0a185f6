# The plotting module (tools/plot/reloc_plot.py) under pytest with Debian's python3: every picture
# kind from small fixtures, checked through matplotlib's objects, and its CLI's errors. Skipped
# (exit 77) where that python has no matplotlib or pytest.
find_program(RELOC_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RELOC_SYSTEM_PYTHON)
  return()
endif()
add_test(NAME plot_tests COMMAND ${RELOC_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_pytest.py)
set_tests_properties(plot_tests PROPERTIES LABELS fast TIMEOUT 120 SKIP_RETURN_CODE 77
  # PYTHONDONTWRITEBYTECODE: nothing written into the source tree; MPLCONFIGDIR: no ~/.cache use.
  ENVIRONMENT "RELOC_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;MPLCONFIGDIR=${CMAKE_BINARY_DIR}/tests/plot/mplconfig")
