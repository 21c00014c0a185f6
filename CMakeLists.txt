cmake_minimum_required(VERSION 3.22)
# C is enabled too: PCL's VTK pulls an MPI target that needs it.
project(reloc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(RELOC_WITH_DDS "Build the DDS services (server, client, trainer service)" ON)
option(RELOC_WITH_TORCH "Build the ML core (models, trainer) on libtorch" ON)
option(RELOC_WITH_OPENMP "Parallelise geometry and simulation with OpenMP" ON)
option(RELOC_BUILD_TESTS "Build the gtest suites" ON)
option(RELOC_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(RELOC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(RELOC_WERROR "Treat warnings as errors" OFF)
option(RELOC_BUILD_FUZZERS "Build libFuzzer targets in tests/fuzz (clang; see scripts/fuzz)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RelocWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features registration filters)
if(RELOC_WITH_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()
if(RELOC_WITH_TORCH)
  find_package(Torch REQUIRED)
endif()
if(RELOC_WITH_DDS)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps REQUIRED)
  find_program(FASTDDSGEN fastddsgen REQUIRED)
endif()
if(RELOC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(RELOC_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
# The Python API (python/) needs the ML core; sanitized builds leave it out (the interpreter would
# need the ASan runtime preloaded).
set(_python_default OFF)
if(RELOC_WITH_TORCH AND NOT RELOC_SANITIZE AND NOT RELOC_BUILD_FUZZERS)
  # Debian's interpreter (the one scripts/install-deps gives pytest), not whatever python3 comes
  # first on PATH (pyenv, conda); -DPython_EXECUTABLE=... picks another.
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  set(_python_default ${pybind11_FOUND})
endif()
option(RELOC_BUILD_PYTHON "Build the Python API (python/; default: on when pybind11 is found)" ${_python_default})

if(RELOC_BUILD_FUZZERS)
  # Coverage instrumentation for everything the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RELOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan Eigen switches to its hand-made aligned malloc, while the prebuilt PCL frees with
  # plain free(): ASan reports "free on address which was not malloc()-ed" inside PCL. Keep the
  # allocator PCL was built with.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# Libraries in layers, one folder and one target each; a layer includes and links only from layers
# below it (tests/layers checks it; the order is defined there and drawn in the README):
#   core < io < sim < eval, mapbase < models < idl, dds < server, client, trainer < tools, python
add_subdirectory(core)     # reloc_core: Eigen only
add_subdirectory(io)       # reloc_io: files, datasets, results, config, logging
add_subdirectory(sim)      # reloc_sim_lib
add_subdirectory(eval)     # reloc_eval_lib
add_subdirectory(mapbase)  # reloc_mapbase_lib (PCL)
if(RELOC_WITH_TORCH)
  add_subdirectory(models)
endif()
if(RELOC_WITH_DDS)
  add_subdirectory(idl)
  add_subdirectory(dds)
  add_subdirectory(client)
  if(RELOC_WITH_TORCH)
    add_subdirectory(server)
  endif()
endif()
if(RELOC_WITH_TORCH)
  add_subdirectory(trainer)
endif()
add_subdirectory(tools)    # programs only
if(RELOC_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(RELOC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(RELOC_BUILD_TESTS)
  add_subdirectory(tests)
elseif(RELOC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
