# Deployment: client-side server choice + failover (two real servers on loopback), the multi-robot
# path compose starts (server, trainer service, two replaying robots) without containers, and a
# structural check of docker/Dockerfile + docker/compose.yaml (no Docker engine runs here).
if(TARGET reloc_client_lib)
  reloc_add_gtest(deploy_directory_test SOURCES server_directory_test.cpp
    LIBS reloc_client_lib LABELS fast TIMEOUT 30)
endif()
if(TARGET reloc_server AND TARGET reloc_client)
  reloc_add_gtest(deploy_failover_test SOURCES failover_test.cpp
    LIBS reloc_client_lib reloc_io LABELS fast TIMEOUT 300)
  add_dependencies(deploy_failover_test reloc_server reloc_client reloc_model reloc_sim)
  if(TARGET reloc_trainer)
    reloc_add_gtest(deploy_fleet_test SOURCES fleet_test.cpp
      LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 300)
    add_dependencies(deploy_fleet_test reloc_server reloc_client reloc_trainer reloc_model reloc_sim)
  endif()
endif()

# Debian's python3 with python3-yaml (scripts/install-deps); no pip packages.
find_program(RELOC_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
# It checks that the build holds every binary the images copy, so only where they are built.
if(RELOC_SYSTEM_PYTHON AND TARGET reloc_server AND TARGET reloc_trainer AND TARGET reloc_model)
  add_test(NAME deploy_structure_test
    COMMAND ${RELOC_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.py
            --source ${CMAKE_SOURCE_DIR} --build ${CMAKE_BINARY_DIR})
  set_tests_properties(deploy_structure_test PROPERTIES LABELS fast TIMEOUT 60)
endif()
