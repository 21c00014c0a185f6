# The ROS 2 front: PointCloud2 decoding (no DDS), and interop with Cyclone DDS when it is installed.
reloc_add_gtest(ros2_pointcloud2_test SOURCES pointcloud2_test.cpp LIBS reloc_io LABELS fast TIMEOUT 60)
if(TARGET reloc_server_lib)
  reloc_add_gtest(ros2_front_test SOURCES ros2_front_test.cpp LIBS reloc_server_lib reloc_io LABELS fast TIMEOUT 60)
  target_include_directories(ros2_front_test PRIVATE ${CMAKE_SOURCE_DIR}/server/src)
endif()

# Interop with an independent DDS stack: Cyclone DDS's own idlc on the same IDL, a client with no
# Fast DDS code, and the real reloc_server as separate processes.
find_package(CycloneDDS CONFIG QUIET)
find_program(CYCLONE_IDLC idlc)
if(NOT CycloneDDS_FOUND OR NOT CYCLONE_IDLC OR NOT TARGET reloc_server)
  message(STATUS "ROS 2 interop test off (needs cyclonedds-dev and the server)")
  return()
endif()
set(_cyc ${CMAKE_CURRENT_BINARY_DIR}/cyclone_gen)
add_custom_command(OUTPUT ${_cyc}/Ros2.c ${_cyc}/Ros2.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_cyc}
  COMMAND ${CYCLONE_IDLC} -x final -o ${_cyc} ${CMAKE_SOURCE_DIR}/idl/Ros2.idl
  DEPENDS ${CMAKE_SOURCE_DIR}/idl/Ros2.idl
  COMMENT "Cyclone idlc Ros2.idl" VERBATIM)
add_executable(cyclone_ros2_client cyclone_ros2_client.cpp ${_cyc}/Ros2.c)
target_include_directories(cyclone_ros2_client PRIVATE ${_cyc})
target_link_libraries(cyclone_ros2_client PRIVATE CycloneDDS::ddsc reloc_io)
# Our warnings on our source only: idlc's generated C is not ours to keep pedantic-clean.
set_source_files_properties(cyclone_ros2_client.cpp PROPERTIES COMPILE_OPTIONS
  "-Wall;-Wextra;-Wpedantic;-Wshadow=local;-Wnon-virtual-dtor;-Wno-unused-parameter")
reloc_add_gtest(ros2_interop_test SOURCES ros2_interop_test.cpp LIBS reloc_models reloc_io LABELS fast TIMEOUT 300)
target_include_directories(ros2_interop_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/dds)
add_dependencies(ros2_interop_test cyclone_ros2_client reloc_server reloc_model reloc_sim)
