reloc_add_gtest(sim_tests
  SOURCES test_world.cpp test_lidar.cpp test_traversal.cpp test_dataset.cpp test_cli.cpp test_site.cpp test_odometry.cpp
  LIBS reloc_sim_lib reloc_io
  LABELS fast
  TIMEOUT 120)
if(RELOC_WITH_OPENMP)
  target_link_libraries(sim_tests PRIVATE OpenMP::OpenMP_CXX)  # omp_set_num_threads
endif()
# The CLI tests run the built executable.
add_dependencies(sim_tests reloc_sim)
