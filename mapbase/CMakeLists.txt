# reloc_mapbase_lib: the map-based baseline (FPFH + RANSAC global registration, ICP refinement on
# a prebuilt map; PCL, privately). The reloc_mapbase program is in tools/mapbase.
add_library(reloc_mapbase_lib STATIC src/map_localizer.cpp)
target_include_directories(reloc_mapbase_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(reloc_mapbase_lib SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(reloc_mapbase_lib PUBLIC reloc_io PRIVATE ${PCL_LIBRARIES})
if(RELOC_WITH_OPENMP)
  target_link_libraries(reloc_mapbase_lib PRIVATE OpenMP::OpenMP_CXX)  # PCL's *OMP estimators
endif()
reloc_set_warnings(reloc_mapbase_lib)
