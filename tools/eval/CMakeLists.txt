# reloc_eval: the evaluation CLI on reloc_eval_lib (eval/).
add_executable(reloc_eval main.cpp)
target_link_libraries(reloc_eval PRIVATE reloc_eval_lib reloc_io CLI11::CLI11 spdlog::spdlog)
reloc_set_warnings(reloc_eval)
