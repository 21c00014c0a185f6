# Fuzz targets for every decoder of outside bytes. Each target is one LLVMFuzzerTestOneInput:
#  - RELOC_BUILD_FUZZERS=ON (clang): real libFuzzer binaries fuzz_<name>  (scripts/fuzz runs them)
#  - otherwise: fuzz_regress_<name> replays the seed corpus + found crashes through the same entry
#    point as an ordinary test, so every crash a fuzzer found stays a regression test.

set(_models_src ${CMAKE_SOURCE_DIR}/models/src/bundle.cpp ${CMAKE_SOURCE_DIR}/models/src/profile.cpp)
set(_velodyne_src ${CMAKE_SOURCE_DIR}/client/src/velodyne.cpp ${CMAKE_SOURCE_DIR}/client/src/pcap.cpp)

function(reloc_fuzz name)
  cmake_parse_arguments(A "" "" "SOURCES;INCLUDES;LIBS" ${ARGN})
  set(_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(RELOC_BUILD_FUZZERS)
    add_executable(fuzz_${name} fuzz_${name}.cpp ${A_SOURCES})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set(_t fuzz_${name})
  else()
    add_executable(fuzz_regress_${name} fuzz_${name}.cpp regress_main.cpp ${A_SOURCES})
    set(_t fuzz_regress_${name})
    add_test(NAME fuzz_regress_${name} COMMAND fuzz_regress_${name} ${_corpus})
    set_tests_properties(fuzz_regress_${name} PROPERTIES LABELS fast TIMEOUT 120)
  endif()
  target_link_libraries(${_t} PRIVATE reloc_io ${A_LIBS})
  target_include_directories(${_t} PRIVATE ${A_INCLUDES})
endfunction()

foreach(_n kitti_bin nclt_bin oxford_bin pcd ply poses config results_csv)
  reloc_fuzz(${_n})
endforeach()
reloc_fuzz(safetensors SOURCES ${_models_src} INCLUDES ${CMAKE_SOURCE_DIR}/models/include)
reloc_fuzz(velodyne SOURCES ${_velodyne_src} INCLUDES ${CMAKE_SOURCE_DIR}/client/include)
reloc_fuzz(pcap SOURCES ${_velodyne_src} INCLUDES ${CMAKE_SOURCE_DIR}/client/include)
# The trainer's job config (torch-free: job_config.cpp on nlohmann and reloc_io).
reloc_fuzz(job_config SOURCES ${CMAKE_SOURCE_DIR}/trainer/src/job_config.cpp
  INCLUDES ${CMAKE_SOURCE_DIR}/trainer/include)
# A ScanRequest sample's CDR bytes through the generated deserializer and the server's validation
# (needs the DDS layer: scripts/fuzz builds with it, without libtorch).
# A ModelReady sample the same way, then the model-root confinement of its path.
if(TARGET reloc_dds)
  reloc_fuzz(scan_request LIBS reloc_dds)
  reloc_fuzz(model_ready LIBS reloc_dds)
endif()
