# reloc_sim_lib: the synthetic LiDAR world, sensor, traversals and dataset writer (linked by the
# reloc_sim program in tools/sim, tests and benchmarks). Public headers: reloc/sim/*.hpp.
add_library(reloc_sim_lib STATIC
  src/point_class.cpp
  src/world.cpp
  src/world_gen.cpp
  src/site_gen.cpp
  src/gen_objects.cpp
  src/raycast.cpp
  src/lidar.cpp
  src/traversal.cpp
  src/walk.cpp
  src/generate.cpp
  src/odometry.cpp
  src/preview.cpp)
target_include_directories(reloc_sim_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# lidar.hpp returns PointLabel (reloc/io/labels.hpp); generate.hpp takes nlohmann::json (via reloc_io).
target_link_libraries(reloc_sim_lib PUBLIC reloc_io)
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_sim_lib PRIVATE OpenMP::OpenMP_CXX)
endif()
reloc_set_warnings(reloc_sim_lib)
