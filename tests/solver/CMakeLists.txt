# Solver tests: synthetic correspondence sets with a known pose (fast, < 30 s in Release).
reloc_add_gtest(test_solver SOURCES test_solver.cpp test_solver_edge.cpp LIBS reloc_core
  LABELS fast TIMEOUT 120)
# The subsampling-rule test calls solver_detail::subsample_indices directly.
target_include_directories(test_solver PRIVATE ${CMAKE_SOURCE_DIR}/core/src)
