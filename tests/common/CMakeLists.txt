reloc_add_gtest(test_common
  SOURCES test_geometry.cpp test_voxelize.cpp test_cloud_io.cpp test_dataset.cpp test_config.cpp
  LIBS reloc_io reloc_sim_lib)  # reloc_sim_lib: the class names of the labels test
