# Programs only (libraries live in their layer's folder): each subfolder is one executable, or a
# script (plot/); folders with a CMakeLists.txt add themselves.
file(GLOB _subdirs RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(_f ${_subdirs})
  get_filename_component(_dir ${_f} DIRECTORY)
  add_subdirectory(${_dir})
endforeach()
