cmake_minimum_required(VERSION 3.25)
project(doggy
  VERSION 0.1.0
  DESCRIPTION "Model predictive control research platform for the Doggy ball-batting robot"
  LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DOGGY_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DOGGY_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(DOGGY_WARNINGS_AS_ERRORS "Treat warnings in doggy's own code as errors" ON)
option(DOGGY_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DOGGY_NATIVE "Optimise for the building machine's CPU (-march=native, AVX-512 off)" OFF)
# The firmware alone: the Cortex-M4 cross build (preset m4) and the fuzzers (preset fuzz) need
# none of the host libraries, so they neither look for them nor build anything that uses them.
option(DOGGY_FIRMWARE_ONLY "Build only firmware/ (cross builds, fuzzing)" OFF)
option(DOGGY_FUZZ "Build the libFuzzer harnesses (clang; with DOGGY_FIRMWARE_ONLY)" OFF)

if(DOGGY_NATIVE)
  # The 12 × 12 products of the Riccati step and the linearisation gain most from AVX2/FMA.
  # AVX-512 stays off: GCC 12 reports false -Wmaybe-uninitialized in Eigen's AVX-512 kernels,
  # which -Werror would turn into a failed build, and 12-wide rows gain nothing from 8 lanes.
  add_compile_options(-march=native -mno-avx512f)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(DoggyWarnings)

if(DOGGY_FIRMWARE_ONLY)
  add_subdirectory(firmware)
  if(DOGGY_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
  return()
endif()

include(DoggyDependencies)

# The directory that holds the shipped robot parameter file; compiled into the
# binaries as the default for --params so `doggy simulate` works from anywhere.
set(DOGGY_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
# The Cortex-M4 build (preset m4) that processor in the loop and its tests run in QEMU; its
# images are in <this>/firmware/*.elf.
set(DOGGY_M4_BUILD_DIR "${DOGGY_SOURCE_DIR}/build/m4" CACHE PATH "The m4 preset's build folder (firmware images for QEMU)")

# Dependencies point one way: firmware <- robot <- problems <- solvers <- experiments.
add_subdirectory(firmware)
add_subdirectory(robot)
add_subdirectory(problems)
add_subdirectory(solvers)
add_subdirectory(experiments)

if(DOGGY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
