cmake_minimum_required(VERSION 3.25)
project(tlsbim VERSION 0.1.0 LANGUAGES C CXX)

# Release unless the user chose a build type (single-config generators only).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BUILD_TESTING "Build the GoogleTest suite" ON)
option(TLSBIM_BUILD_BENCH "Build the Google Benchmark programs" ON)
# libFuzzer targets (needs Clang; instruments the whole build, so off unless asked for).
option(TLSBIM_BUILD_FUZZERS "Build the libFuzzer targets (needs Clang)" OFF)

# A fuzzing build instruments the libraries too, not only the harnesses (coverage 12 edges in 30 s
# with the harness alone, hundreds with the library): every target gets the fuzzer's coverage
# hooks and the sanitizers; the fuzz targets link libFuzzer's main (tests/CMakeLists.txt).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND TLSBIM_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# AddressSanitizer + UndefinedBehaviorSanitizer with the default compiler (gcc 12 as it is):
# cmake --preset asan (CMakePresets.json), or -DTLSBIM_SANITIZE=ON.
option(TLSBIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(TLSBIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TlsbimTarget)
include(TlsbimDependencies)

# Where the built-in scenes live; the CLI also honours $TLSBIM_SCENE_PATH.
set(TLSBIM_SCENE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/scenes)

# One library per top-level folder, in dependency order (DESIGN.md's table).
add_subdirectory(common)
add_subdirectory(devices)
add_subdirectory(scene)
add_subdirectory(simulators)
add_subdirectory(acquisition)
add_subdirectory(registration)
add_subdirectory(processing)
add_subdirectory(fmdb)
add_subdirectory(furniture)
add_subdirectory(evaluation)
add_subdirectory(apps)

if(BUILD_TESTING)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TLSBIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
