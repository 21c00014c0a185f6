# reloc_eval_lib: metrics, tables, per-class join, plot data (CSV), confidence-gate calibration;
# reloc_eval: the CLI.
add_library(reloc_eval_lib STATIC
  src/correspondences.cpp
  src/gate.cpp
  src/metrics.cpp
  src/per_class.cpp
  src/report.cpp
  src/run.cpp)
target_include_directories(reloc_eval_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reloc_eval_lib PUBLIC reloc_common)
reloc_set_warnings(reloc_eval_lib)

add_executable(reloc_eval src/main.cpp)
target_link_libraries(reloc_eval PRIVATE reloc_eval_lib CLI11::CLI11)
reloc_set_warnings(reloc_eval)
