reloc_add_gtest(eval_tests
  SOURCES test_metrics.cpp test_report.cpp test_plot_data.cpp test_per_class.cpp test_run.cpp test_gate.cpp test_column_stats.cpp
  LIBS reloc_eval_lib
  LABELS fast TIMEOUT 120)
add_dependencies(eval_tests reloc_eval)  # the CLI test runs the executable
