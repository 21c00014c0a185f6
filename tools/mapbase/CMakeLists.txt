# reloc_mapbase: the map-based baseline's CLI (build / localize) on reloc_mapbase_lib (mapbase/).
add_executable(reloc_mapbase main.cpp)
target_link_libraries(reloc_mapbase PRIVATE reloc_mapbase_lib reloc_io CLI11::CLI11 spdlog::spdlog)
reloc_set_warnings(reloc_mapbase)
