# reloc_sim: world / sensor / trajectory library (linked by tests and benchmarks) + the CLI.
add_library(reloc_sim_lib STATIC
  world.cpp world_gen.cpp site_gen.cpp gen_objects.cpp raycast.cpp lidar.cpp traversal.cpp walk.cpp
  generate.cpp preview.cpp)
target_include_directories(reloc_sim_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(reloc_sim_lib PUBLIC reloc_common)
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_sim_lib PUBLIC OpenMP::OpenMP_CXX)
endif()
reloc_set_warnings(reloc_sim_lib)

add_executable(reloc_sim main.cpp)
target_link_libraries(reloc_sim PRIVATE reloc_sim_lib CLI11::CLI11 spdlog::spdlog)
reloc_set_warnings(reloc_sim)
