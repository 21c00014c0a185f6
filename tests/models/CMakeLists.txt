if(NOT TARGET reloc_models)  # RELOC_WITH_TORCH=OFF
  return()
endif()
reloc_add_gtest(test_models_sparse SOURCES test_sparse.cpp LIBS reloc_models reloc_io TIMEOUT 120)
reloc_add_gtest(test_models_networks SOURCES test_networks.cpp LIBS reloc_models reloc_io TIMEOUT 120)
reloc_add_gtest(test_models_bundle SOURCES test_bundle.cpp LIBS reloc_models reloc_io TIMEOUT 120)
if(TARGET reloc_model)
  add_dependencies(test_models_bundle reloc_model)  # the set-gate test runs the executable
endif()
reloc_add_gtest(test_models_localizer SOURCES test_localizer.cpp LIBS reloc_models reloc_io TIMEOUT 120)
reloc_add_gtest(test_models_pretrained SOURCES test_pretrained.cpp LIBS reloc_models reloc_io TIMEOUT 120)
