# reloc_io: point-cloud files (KITTI/NCLT/Oxford bin, PCD/PLY, labels), ROS PointCloud2, datasets,
# results CSV, JSON config files, SHA-256 of files, logging set-up, progress lines, the tracker's
# command-line options, paths confined to a directory. On reloc_core.
# PCL (PCD/PLY), spdlog and OpenSSL stay private: no public header includes them.
add_library(reloc_io STATIC
  src/cloud_io.cpp
  src/cloud_io_pcl.cpp
  src/pcd_header.cpp
  src/ply_header.cpp
  src/pointcloud2.cpp
  src/dataset.cpp
  src/dataset_external.cpp
  src/results_csv.cpp
  src/config.cpp
  src/sha256.cpp
  src/log.cpp
  src/progress.cpp
  src/tracker_options.cpp
  src/confined_path.cpp)
target_include_directories(reloc_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(reloc_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# dataset.hpp and config.hpp take nlohmann::json.
target_link_libraries(reloc_io PUBLIC reloc_core nlohmann_json::nlohmann_json
  PRIVATE spdlog::spdlog CLI11::CLI11 ${PCL_LIBRARIES})
# SHA-256 of bundles (sha256.hpp); the header does not expose OpenSSL.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(reloc_io PRIVATE OpenSSL::Crypto)
set_target_properties(reloc_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
reloc_set_warnings(reloc_io)
