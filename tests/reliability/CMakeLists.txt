# Reliability and security over DDS against real reloc_server processes (issue 10).
if(TARGET reloc_server AND TARGET reloc_client_lib)
  reloc_add_gtest(reliability_bad_input_test SOURCES bad_input_test.cpp
    LIBS reloc_client_lib LABELS slow TIMEOUT 600)
  # unverified: with another training job on both cores the restarted server's first reply took
  # 2.1-2.8 s (limit 2 s) in 2 of 4 runs (0.2-0.8 s otherwise); the truncated-bundle case passes.
  reloc_add_gtest(reliability_fault_test SOURCES fault_test.cpp
    LIBS reloc_client_lib LABELS "slow;unverified" TIMEOUT 300)
  if(TARGET reloc_trainer)
    # unverified: resuming a killed job fails while the trainer's checkpoints are being reworked.
    reloc_add_gtest(reliability_trainer_fault_test SOURCES trainer_fault_test.cpp
      LIBS reloc_client_lib LABELS "slow;unverified" TIMEOUT 400)
    add_dependencies(reliability_trainer_fault_test reloc_trainer reloc_sim reloc_model)
  endif()
  reloc_add_gtest(reliability_security_test SOURCES security_test.cpp
    LIBS reloc_client_lib LABELS slow TIMEOUT 600)
  foreach(t reliability_bad_input_test reliability_fault_test reliability_security_test)
    # The tests run these executables from RELOC_BUILD_DIR.
    add_dependencies(${t} reloc_server reloc_model)
  endforeach()
endif()
