# Generated DDS types: fastddsgen runs at build time; its output lives in the build dir only.
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_idls Localization Training Ros2)  # Ros2: the ROS 2 standard messages (server/src/ros2_front.cpp)
set(_srcs)
foreach(_n ${_idls})
  set(_out ${_gen}/${_n}.cxx ${_gen}/${_n}PubSubTypes.cxx ${_gen}/${_n}TypeObject.cxx
           ${_gen}/${_n}.h ${_gen}/${_n}PubSubTypes.h ${_gen}/${_n}TypeObject.h)
  add_custom_command(OUTPUT ${_out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
    COMMAND ${FASTDDSGEN} -replace -typeobject -d ${_gen} ${CMAKE_CURRENT_SOURCE_DIR}/${_n}.idl
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${_n}.idl
    COMMENT "fastddsgen ${_n}.idl" VERBATIM)
  list(APPEND _srcs ${_out})
endforeach()
add_library(reloc_idl STATIC ${_srcs})
target_include_directories(reloc_idl SYSTEM PUBLIC ${_gen})
target_link_libraries(reloc_idl PUBLIC fastrtps fastcdr)
set_target_properties(reloc_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
