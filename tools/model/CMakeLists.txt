add_executable(reloc_model main.cpp)
target_link_libraries(reloc_model PRIVATE reloc_models CLI11::CLI11)
reloc_set_warnings(reloc_model)
