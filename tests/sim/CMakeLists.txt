reloc_add_gtest(sim_tests
  SOURCES test_world.cpp test_lidar.cpp test_traversal.cpp test_dataset.cpp test_cli.cpp test_site.cpp
  LIBS reloc_sim_lib
  LABELS fast
  TIMEOUT 120)
# The CLI tests run the built executable.
add_dependencies(sim_tests reloc_sim)
