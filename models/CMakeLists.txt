# The safetensors / manifest decoder without torch (for the fuzzer and light tools).
add_library(reloc_bundle_format src/profile.cpp src/bundle.cpp)
target_include_directories(reloc_bundle_format PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reloc_bundle_format PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)
# PIC: the Python extension (python/) links these static libraries into a shared object.
set_target_properties(reloc_bundle_format PROPERTIES POSITION_INDEPENDENT_CODE ON)
reloc_set_warnings(reloc_bundle_format)

# The ML core: sparse tensors, networks, bundles, the Localizer. Torch stays out of localizer.hpp,
# bundle.hpp and profile.hpp so services that only localize compile fast.
add_library(reloc_models
  src/sparse.cpp
  src/sparse_fused.cpp
  src/backbone.cpp
  src/heads.cpp
  src/flops.cpp
  src/model_io.cpp
  src/threads.cpp
  src/localizer.cpp)
target_include_directories(reloc_models PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# reloc_core: localizer.hpp (the result, solver options) and sparse.hpp (voxelize.hpp); torch:
# networks.hpp, sparse.hpp and model_io.hpp include it.
target_link_libraries(reloc_models PUBLIC reloc_bundle_format reloc_core ${TORCH_LIBRARIES} PRIVATE ${CMAKE_DL_LIBS})
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_models PRIVATE OpenMP::OpenMP_CXX)
endif()
set_target_properties(reloc_models PROPERTIES POSITION_INDEPENDENT_CODE ON)  # python/ links it
reloc_set_warnings(reloc_models)

