# The Python API: package `reloc` = reloc/__init__.py + the pybind11 extension `reloc._reloc`,
# laid out in the build tree as ${CMAKE_CURRENT_BINARY_DIR}/reloc (PYTHONPATH=<build>/python).
if(NOT RELOC_WITH_TORCH)
  message(FATAL_ERROR "RELOC_BUILD_PYTHON needs RELOC_WITH_TORCH (the in-process Localizer)")
endif()
if(NOT pybind11_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG REQUIRED)  # Debian: pybind11-dev
endif()

set(_srcs src/module.cpp src/arrays.cpp src/io.cpp src/localizer.cpp)
if(TARGET reloc_client_lib)  # RELOC_WITH_DDS
  list(APPEND _srcs src/client.cpp)
endif()
pybind11_add_module(reloc_python MODULE ${_srcs})
set_target_properties(reloc_python PROPERTIES OUTPUT_NAME _reloc
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/reloc)
target_link_libraries(reloc_python PRIVATE reloc_models reloc_io)
if(TARGET reloc_client_lib)
  target_link_libraries(reloc_python PRIVATE reloc_client_lib)
  target_compile_definitions(reloc_python PRIVATE RELOC_PYTHON_WITH_CLIENT=1)
endif()
reloc_set_warnings(reloc_python)

# The pure-Python part next to the extension (re-copied whenever it changes).
set(_init ${CMAKE_CURRENT_BINARY_DIR}/reloc/__init__.py)
add_custom_command(OUTPUT ${_init}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/reloc/__init__.py ${_init}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reloc/__init__.py VERBATIM)
add_custom_target(reloc_python_package ALL DEPENDS ${_init})
add_dependencies(reloc_python reloc_python_package)
# For tests/python: where the package is, and the interpreter it was built for.
set(RELOC_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL "PYTHONPATH for the built reloc package")
set(RELOC_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the interpreter reloc is built for")

install(TARGETS reloc_python LIBRARY DESTINATION lib/python3/dist-packages/reloc)
install(FILES reloc/__init__.py DESTINATION lib/python3/dist-packages/reloc)
