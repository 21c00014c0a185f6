# reloc_core: geometry (poses, pose errors), point clouds, voxelization, the SC2-PCR and RANSAC
# solvers with their SIMD kernels, the per-robot pose tracker and the localization result a client
# or the wire needs.
# Eigen only: no PCL, no spdlog, no JSON, no DDS, no libtorch (OpenMP privately, for the solvers).
add_library(reloc_core STATIC
  src/geometry.cpp
  src/voxelize.cpp
  src/solver_common.cpp
  src/solver_ransac.cpp
  src/solver_sc2pcr.cpp
  src/solver_sc2pcr_kernels.cpp
  src/localize_result.cpp
  src/pose_tracker.cpp)
target_include_directories(reloc_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reloc_core PUBLIC Eigen3::Eigen)
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_core PRIVATE OpenMP::OpenMP_CXX)
endif()
set_target_properties(reloc_core PROPERTIES POSITION_INDEPENDENT_CODE ON)  # python/ links it
reloc_set_warnings(reloc_core)
