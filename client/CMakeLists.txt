# Client library (no libtorch, no models headers) + the reloc_client CLI.
add_library(reloc_client_lib STATIC src/client.cpp src/server_directory.cpp src/velodyne.cpp src/pcap.cpp
  src/odometry_topic.cpp)
target_include_directories(reloc_client_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# client.hpp: reloc/dds/participant.hpp, the wire types, PointCloud and LocalizeResult (core).
target_link_libraries(reloc_client_lib PUBLIC reloc_dds reloc_core PRIVATE reloc_io spdlog::spdlog)
set_target_properties(reloc_client_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)  # python/ links it
reloc_set_warnings(reloc_client_lib)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
  add_executable(reloc_client src/main.cpp src/replay.cpp src/live.cpp src/status.cpp)
  target_link_libraries(reloc_client PRIVATE reloc_client_lib reloc_io CLI11::CLI11 spdlog::spdlog
    nlohmann_json::nlohmann_json)
  reloc_set_warnings(reloc_client)
  install(TARGETS reloc_client RUNTIME DESTINATION bin)
endif()
