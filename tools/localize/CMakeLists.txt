# In-process localization over a dataset (no DDS): the accuracy benchmark's runner.
if(NOT RELOC_WITH_TORCH)
  return()
endif()
add_executable(reloc_localize main.cpp tracked.cpp)
target_link_libraries(reloc_localize PRIVATE reloc_models reloc_eval_lib reloc_io CLI11::CLI11
  spdlog::spdlog)
reloc_set_warnings(reloc_localize)
