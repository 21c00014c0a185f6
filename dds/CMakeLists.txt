# Thin DDS layer shared by server, client and trainer service: profiles, topics, conversions.
add_library(reloc_dds STATIC src/participant.cpp src/convert.cpp src/security.cpp)
target_include_directories(reloc_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  # Only the torch-free Localizer header (plain structs); reloc_dds never links the models.
  ${CMAKE_SOURCE_DIR}/models/include)
target_link_libraries(reloc_dds PUBLIC reloc_idl reloc_common CLI11::CLI11)
target_compile_definitions(reloc_dds PRIVATE
  RELOC_DDS_DEFAULT_PROFILES="${CMAKE_CURRENT_SOURCE_DIR}/profiles/reloc_profiles.xml")
set_target_properties(reloc_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)
reloc_set_warnings(reloc_dds)
install(FILES profiles/reloc_profiles.xml DESTINATION share/reloc)
