# bench_solver: SC2-PCR vs RANSAC on synthetic correspondences (--sweep prints the markdown table).
add_executable(bench_solver bench_solver.cpp)
target_link_libraries(bench_solver PRIVATE reloc_core benchmark::benchmark)
target_include_directories(bench_solver PRIVATE ${CMAKE_SOURCE_DIR}/tests/solver)
reloc_set_warnings(bench_solver)
