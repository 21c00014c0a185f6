# bench_sim: one HDL-32E scan on the bench world, on one core and on all cores.
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE reloc_sim_lib benchmark::benchmark)
if(RELOC_WITH_OPENMP)
  target_link_libraries(bench_sim PRIVATE OpenMP::OpenMP_CXX)  # omp_set_num_threads
endif()
reloc_set_warnings(bench_sim)
