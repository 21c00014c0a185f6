# Server pieces whose logic is pure: the fair request queue, the duplicate filter, version order,
# the choice of confidence gate, the per-robot tracks.
if(NOT TARGET reloc_server_lib)
  return()
endif()
reloc_add_gtest(server_unit_test SOURCES work_queue_test.cpp admission_test.cpp gate_test.cpp track_table_test.cpp
  LIBS reloc_server_lib LABELS fast TIMEOUT 60)
