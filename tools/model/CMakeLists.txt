# reloc_model: bundle info (parameters, bytes, FLOPs) and seeded random bundles; needs the ML core.
if(NOT RELOC_WITH_TORCH)
  return()
endif()
add_executable(reloc_model main.cpp)
target_link_libraries(reloc_model PRIVATE reloc_models reloc_io CLI11::CLI11)
reloc_set_warnings(reloc_model)
