# reloc_sim: the simulator's CLI (generate / preview) on reloc_sim_lib (sim/).
add_executable(reloc_sim main.cpp)
target_link_libraries(reloc_sim PRIVATE reloc_sim_lib reloc_io CLI11::CLI11 spdlog::spdlog)
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_sim PRIVATE OpenMP::OpenMP_CXX)
endif()
reloc_set_warnings(reloc_sim)
