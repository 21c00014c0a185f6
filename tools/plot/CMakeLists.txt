# reloc_plot: PNG raster canvas + SVG writer + line/scatter/bar chart helpers (eval, trainer curves).
add_library(reloc_plot STATIC
  src/canvas.cpp
  src/png_io.cpp
  src/colormap.cpp
  src/font.cpp
  src/chart_layout.cpp
  src/chart_png.cpp
  src/svg.cpp)
target_include_directories(reloc_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(reloc_plot PRIVATE PNG::PNG)
reloc_set_warnings(reloc_plot)
