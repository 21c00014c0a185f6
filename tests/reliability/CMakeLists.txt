# Reliability and security over DDS against real reloc_server processes (issue 10).
if(TARGET reloc_server AND TARGET reloc_client_lib)
  reloc_add_gtest(reliability_bad_input_test SOURCES bad_input_test.cpp
    LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 600)
  # Server SIGKILL + restart (resume < 2 s: the server warms libtorch up before it reads requests),
  # truncated ModelReady bundle, ModelReady rollback, version and content (sha256) mismatch refused.
  reloc_add_gtest(reliability_fault_test SOURCES fault_test.cpp
    LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 300)
  if(TARGET reloc_trainer)
    # Trainer killed mid-job resumes from its checkpoint; unwritable output dir fails the job.
    reloc_add_gtest(reliability_trainer_fault_test SOURCES trainer_fault_test.cpp
      LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 400)
    add_dependencies(reliability_trainer_fault_test reloc_trainer reloc_sim reloc_model)
  endif()
  reloc_add_gtest(reliability_security_test SOURCES security_test.cpp
    LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 600 ARGS --gtest_filter=-Security.LoopbackCapture*)
  # make-pki's layout (two CAs, one bundle per participant) and revocation by CRL.
  reloc_add_gtest(reliability_pki_test SOURCES pki_test.cpp
    LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 300)
  # The wire capture needs root (AF_PACKET): its own entry, reported skipped (exit 77) without it.
  reloc_add_gtest_run(reliability_security_capture_test EXECUTABLE reliability_security_test
    ARGS --gtest_filter=Security.LoopbackCapture* LABELS slow TIMEOUT 600 SKIP_RETURN_CODE 77)
  # It captures everything on loopback: another test's plaintext DDS discovery (the unsecured
  # participants of reliability_security_test, run beside it under ctest -j) would read as a leak.
  set_tests_properties(reliability_security_capture_test PROPERTIES RUN_SERIAL TRUE)
  # In-process server: a throwing localization is answered internal, a flooding robot overloaded.
  reloc_add_gtest(reliability_worker_test SOURCES worker_test.cpp
    LIBS reloc_server_lib reloc_client_lib reloc_io LABELS slow TIMEOUT 300)
  # Server and robot in two network namespaces over a veth pair with 10 % loss and a 5 s
  # partition (tc netem). Needs root: reported skipped (exit 77) without it; CI runs as root.
  reloc_add_gtest(reliability_netem_test SOURCES netem_test.cpp
    LIBS reloc_client_lib reloc_io LABELS slow TIMEOUT 300 SKIP_RETURN_CODE 77)
  foreach(t reliability_bad_input_test reliability_fault_test reliability_security_test reliability_worker_test
      reliability_netem_test reliability_pki_test)
    # The tests run these executables from RELOC_BUILD_DIR.
    add_dependencies(${t} reloc_server reloc_model)
  endforeach()
endif()
