# reloc_eval_lib: metrics, column statistics, tables, per-class join, plot data (CSV), confidence-gate calibration.
# The reloc_eval program is in tools/eval.
add_library(reloc_eval_lib STATIC
  src/column_stats.cpp
  src/correspondences.cpp
  src/gate.cpp
  src/metrics.cpp
  src/per_class.cpp
  src/report.cpp
  src/run.cpp)
target_include_directories(reloc_eval_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# per_class.hpp names the simulator's point classes (reloc/sim/point_class.hpp).
target_link_libraries(reloc_eval_lib PUBLIC reloc_io reloc_sim_lib PRIVATE spdlog::spdlog)
reloc_set_warnings(reloc_eval_lib)
