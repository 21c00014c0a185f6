if(NOT TARGET reloc_trainer_lib)
  return()
endif()
reloc_add_gtest(test_trainer_config SOURCES test_job_config.cpp LIBS reloc_trainer_lib reloc_io LABELS fast TIMEOUT 60)
# The auto scene geometry rule (torch-free, synthetic scans).
reloc_add_gtest(test_trainer_geometry SOURCES test_scene_geometry.cpp LIBS reloc_trainer_lib reloc_io reloc_core LABELS fast TIMEOUT 60)
target_include_directories(test_trainer_geometry PRIVATE ${PROJECT_SOURCE_DIR}/trainer/src)
# The per-step training log the training-curve picture is drawn from (torch-free).
reloc_add_gtest(test_trainer_log SOURCES test_train_log.cpp LIBS reloc_trainer_lib reloc_io LABELS fast TIMEOUT 30)
target_include_directories(test_trainer_log PRIVATE ${PROJECT_SOURCE_DIR}/trainer/src)
# Runs the reloc_trainer executable (resume after SIGKILL, bad jobs).
reloc_add_gtest(test_trainer_cli SOURCES test_trainer_cli.cpp LIBS reloc_trainer_lib reloc_io LABELS "slow" TIMEOUT 400)
add_dependencies(test_trainer_cli reloc_trainer)
# Trains tiny stages 0/1/2 and localizes with the exported bundle. Not in the sanitizer job
# (nosanitize): under ASan libtorch's autograd allocations make its 40-epoch stage 2 run past 24 min
# (stages 0-1 ran clean there); test_trainer_service runs stages 0-2 (3 epochs each) under it.
reloc_add_gtest(test_trainer_learns SOURCES test_trainer_learns.cpp LIBS reloc_trainer_lib reloc_models reloc_io
  LABELS "slow;nosanitize" TIMEOUT 400)
# The service's job queue without DDS: caps on waiting jobs (all, per requester).
reloc_add_gtest(test_trainer_job_queue SOURCES test_job_queue.cpp ${PROJECT_SOURCE_DIR}/trainer/service/job_queue.cpp
  LIBS reloc_trainer_lib reloc_io spdlog::spdlog LABELS fast TIMEOUT 120)
target_include_directories(test_trainer_job_queue PRIVATE ${PROJECT_SOURCE_DIR}/trainer/service)
if(RELOC_WITH_DDS)
  # A real `reloc_trainer serve` process driven by `reloc_trainer submit` over DDS.
  reloc_add_gtest(test_trainer_service SOURCES test_trainer_service.cpp LIBS reloc_io LABELS "slow" TIMEOUT 400)
  add_dependencies(test_trainer_service reloc_trainer)
  if(TARGET reloc_server AND TARGET reloc_client_lib)
    # The operator's train -> serve flow: reloc_server with no scene first, then the trainer
    # service, stage 1 and stage 2 as two jobs, the new scene served without a restart (about a
    # minute). nosanitize: its 60-epoch stage 2 is test_trainer_learns' size; the pieces run under
    # ASan in test_trainer_service and dds_server_test.
    reloc_add_gtest(test_train_serve SOURCES test_train_serve.cpp LIBS reloc_client_lib reloc_bundle_format reloc_io
      LABELS "slow;nosanitize" TIMEOUT 400)
    add_dependencies(test_train_serve reloc_trainer reloc_server)
  endif()
endif()
