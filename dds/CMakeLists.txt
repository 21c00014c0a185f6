# Thin DDS layer shared by server, client and trainer service: profiles, topics, conversions.
# The conversions use the torch-free localization result of reloc_core; no models headers here.
add_library(reloc_dds STATIC src/participant.cpp src/convert.cpp src/motion.cpp src/odometry.cpp src/security.cpp)
target_include_directories(reloc_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# reloc_idl: convert.hpp takes the wire types; reloc_core: PointCloud and LocalizeResult; reloc_io
# (private): the strict number parser (text_parse.hpp). CLI11
# and spdlog only in the sources (participant.hpp/security.hpp forward-declare CLI::App).
target_link_libraries(reloc_dds PUBLIC reloc_idl reloc_core PRIVATE reloc_io CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(reloc_dds PRIVATE
  RELOC_DDS_DEFAULT_PROFILES="${CMAKE_CURRENT_SOURCE_DIR}/profiles/reloc_profiles.xml")
set_target_properties(reloc_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)
reloc_set_warnings(reloc_dds)
install(FILES profiles/reloc_profiles.xml DESTINATION share/reloc)
