# DDS round-trip benchmark (ping client + echo responder, no compute).
if(RELOC_WITH_DDS)
  add_executable(reloc_dds_bench dds_bench.cpp)
  target_link_libraries(reloc_dds_bench PRIVATE reloc_client_lib reloc_io CLI11::CLI11 spdlog::spdlog)
  reloc_set_warnings(reloc_dds_bench)
endif()
