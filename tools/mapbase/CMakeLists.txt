add_library(reloc_mapbase_lib STATIC map_localizer.cpp)
target_include_directories(reloc_mapbase_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reloc_mapbase_lib PUBLIC reloc_common)
reloc_set_warnings(reloc_mapbase_lib)

add_executable(reloc_mapbase main.cpp)
target_link_libraries(reloc_mapbase PRIVATE reloc_mapbase_lib CLI11::CLI11)
reloc_set_warnings(reloc_mapbase)
