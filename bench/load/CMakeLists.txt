# Load test: K clients x R Hz x T s against a running reloc_server (run-load starts one).
if(TARGET reloc_client_lib)
  add_executable(reloc_load load.cpp)
  target_link_libraries(reloc_load PRIVATE reloc_client_lib reloc_io CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json)
  reloc_set_warnings(reloc_load)
endif()
