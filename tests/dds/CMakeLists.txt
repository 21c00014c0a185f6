# DDS layer, client library, Velodyne decoder; multi-process server tests when the server exists.
if(NOT TARGET reloc_client_lib)  # RELOC_WITH_DDS=OFF
  return()
endif()
reloc_add_gtest(dds_unit_test SOURCES velodyne_test.cpp convert_test.cpp options_test.cpp odometry_test.cpp
  LIBS reloc_client_lib reloc_io CLI11::CLI11 LABELS fast TIMEOUT 60)
reloc_add_gtest(dds_client_test SOURCES client_loopback_test.cpp
  LIBS reloc_client_lib reloc_io LABELS fast TIMEOUT 120)
add_dependencies(dds_client_test reloc_client)  # the replay test runs the program
if(TARGET reloc_server AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server_test.cpp)
  reloc_add_gtest(dds_server_test SOURCES server_test.cpp
    LIBS reloc_server_lib reloc_client_lib reloc_io nlohmann_json::nlohmann_json LABELS slow TIMEOUT 300)
  # The test runs these executables from RELOC_BUILD_DIR.
  add_dependencies(dds_server_test reloc_server reloc_client reloc_model reloc_sim)
endif()
