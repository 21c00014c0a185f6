# The trainer: jobs (stage 0/1/2) as a library, the `reloc_trainer` executable (run / serve /
# submit). DDS code lives in service/ and is compiled only with RELOC_WITH_DDS.
add_library(reloc_trainer_lib STATIC
  src/job_config.cpp
  src/data.cpp
  src/train_log.cpp
  src/job.cpp
  src/stage_runner.cpp
  src/stage_util.cpp
  src/scene_geometry.cpp
  src/stage0.cpp
  src/probe.cpp
  src/stage1.cpp
  src/stage2.cpp)
target_include_directories(reloc_trainer_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# job_config.hpp takes nlohmann::json; the rest stays private.
target_link_libraries(reloc_trainer_lib PUBLIC nlohmann_json::nlohmann_json
  PRIVATE reloc_models reloc_io spdlog::spdlog)
reloc_set_warnings(reloc_trainer_lib)

set(_app_srcs app/main.cpp app/run_command.cpp)
if(RELOC_WITH_DDS)
  list(APPEND _app_srcs service/serve.cpp service/job_queue.cpp service/submit.cpp)
endif()
add_executable(reloc_trainer ${_app_srcs})
target_include_directories(reloc_trainer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/app ${CMAKE_CURRENT_SOURCE_DIR}/service)
target_link_libraries(reloc_trainer PRIVATE reloc_trainer_lib reloc_io CLI11::CLI11 spdlog::spdlog)
if(RELOC_WITH_DDS)
  target_link_libraries(reloc_trainer PRIVATE reloc_dds reloc_idl)
  target_compile_definitions(reloc_trainer PRIVATE RELOC_TRAINER_WITH_DDS=1)
endif()
reloc_set_warnings(reloc_trainer)
install(TARGETS reloc_trainer DESTINATION bin)
