# reloc_common: geometry, voxelization, dataset IO, solvers, config, logging. No DDS, no libtorch.
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(reloc_common STATIC ${_srcs})
target_include_directories(reloc_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(reloc_common SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_link_libraries(reloc_common PUBLIC Eigen3::Eigen spdlog::spdlog nlohmann_json::nlohmann_json
  ${PCL_LIBRARIES})
# SHA-256 of bundles (sha256.hpp); the header does not expose OpenSSL.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(reloc_common PRIVATE OpenSSL::Crypto)
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_common PUBLIC OpenMP::OpenMP_CXX)
endif()
set_target_properties(reloc_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
reloc_set_warnings(reloc_common)
