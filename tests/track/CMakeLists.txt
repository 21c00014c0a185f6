reloc_add_gtest(track_tests SOURCES test_pose_tracker.cpp LIBS reloc_core)
