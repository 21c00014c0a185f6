# The localization service: library (tests link it) + the reloc_server executable.
add_library(reloc_server_lib STATIC src/server.cpp src/reload.cpp src/stats.cpp src/ros2_front.cpp
  src/duplicate_filter.cpp src/gate.cpp src/track_table.cpp)
target_include_directories(reloc_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# server.hpp includes reloc/dds/convert.hpp, participant.hpp and reloc/models/localizer.hpp.
target_link_libraries(reloc_server_lib PUBLIC reloc_dds reloc_models PRIVATE reloc_io spdlog::spdlog)
reloc_set_warnings(reloc_server_lib)

add_executable(reloc_server src/main.cpp)
target_link_libraries(reloc_server PRIVATE reloc_server_lib reloc_io CLI11::CLI11 spdlog::spdlog)
reloc_set_warnings(reloc_server)
install(TARGETS reloc_server RUNTIME DESTINATION bin)
