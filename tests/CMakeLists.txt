include(GoogleTest)
# node runs the independent web-e57 reader in the tests (scripts/setup.sh installs both).
find_program(TLSBIM_NODE_EXECUTABLE node)
if(NOT TLSBIM_NODE_EXECUTABLE)
  set(TLSBIM_NODE_EXECUTABLE node)
endif()

# tlsbim_test(<name> SOURCES ... DEPS ...): one GoogleTest binary, its tests discovered by ctest.
# The tests' scratch files (fs::temp_directory_path(), node's and Chromium's) go to the build
# tree's test-tmp, emptied when a ctest run starts: /tmp keeps nothing of them, and what a
# failed test wrote stays there to be looked at until the next run.
set(TLSBIM_TEST_TMP "${CMAKE_BINARY_DIR}/test-tmp")
add_test(NAME TestScratch.Reset COMMAND ${CMAKE_COMMAND} -DDIR=${TLSBIM_TEST_TMP} -P ${CMAKE_CURRENT_SOURCE_DIR}/reset_scratch.cmake)
set_tests_properties(TestScratch.Reset PROPERTIES FIXTURES_SETUP test_scratch)

function(tlsbim_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    TLSBIM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    TLSBIM_SCENE_DIR="${TLSBIM_SCENE_DIR}"
    TLSBIM_EXE="$<TARGET_FILE:tlsbim>")
  tlsbim_target_defaults(${name})
  # A sanitized build lists its tests when ctest runs, where the asan test preset's ASAN_OPTIONS
  # apply (listing test_rfid_usb under umockdev's preload needs verify_asan_link_order=0).
  set(discovery "")
  if(TLSBIM_SANITIZE)
    set(discovery DISCOVERY_MODE PRE_TEST)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${discovery}
    PROPERTIES TIMEOUT 600 ENVIRONMENT "TMPDIR=${TLSBIM_TEST_TMP}" FIXTURES_REQUIRED test_scratch)
endfunction()

tlsbim_test(test_common
  SOURCES test_result.cpp test_pose.cpp test_point_cloud_io.cpp test_progress.cpp test_random.cpp
  DEPS tlsbim::common)
tlsbim_test(test_scene
  SOURCES test_scene_validation.cpp test_builtin_scenes.cpp test_building.cpp
  DEPS tlsbim::simulators)
tlsbim_test(test_tls
  SOURCES test_tls_simulator.cpp test_odometry.cpp
  DEPS tlsbim::simulators)
tlsbim_test(test_structure
  SOURCES test_fitting.cpp test_brep.cpp test_structure_input.cpp
  DEPS tlsbim::processing)
tlsbim_test(test_structure_accuracy
  SOURCES test_structure_accuracy.cpp
  DEPS tlsbim::processing tlsbim::evaluation tlsbim::simulators tlsbim::registration tlsbim::furniture)
tlsbim_test(test_openings
  SOURCES test_openings.cpp
  DEPS tlsbim::processing tlsbim::evaluation tlsbim::simulators tlsbim::registration)
tlsbim_test(test_image_files
  SOURCES test_image_files.cpp
  DEPS tlsbim::evaluation opencv_core opencv_imgcodecs)
target_include_directories(test_image_files SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
tlsbim_test(test_furniture
  SOURCES test_furniture.cpp
  DEPS tlsbim::furniture tlsbim::evaluation tlsbim::simulators tlsbim::registration)
tlsbim_test(test_leg_patterns
  SOURCES test_leg_patterns.cpp
  DEPS tlsbim::furniture)
tlsbim_test(test_fmdb
  SOURCES test_fmdb.cpp
  DEPS tlsbim::fmdb SQLite::SQLite3)
add_dependencies(test_fmdb tlsbim)
find_program(TLSBIM_CHROMIUM_EXECUTABLE chromium)
if(NOT TLSBIM_CHROMIUM_EXECUTABLE)
  set(TLSBIM_CHROMIUM_EXECUTABLE chromium)
endif()
tlsbim_test(test_cli
  SOURCES test_cli.cpp export_checks.cpp
  DEPS tlsbim::acquisition tlsbim::common tlsbim::devices tlsbim::processing opencv_core opencv_imgcodecs)
target_include_directories(test_cli SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(test_cli tlsbim)
target_compile_definitions(test_cli PRIVATE
  TLSBIM_NODE="${TLSBIM_NODE_EXECUTABLE}"
  TLSBIM_WEB_E57="${CMAKE_BINARY_DIR}/npm/node_modules/web-e57"
  TLSBIM_TEST_TOOLS="${CMAKE_CURRENT_SOURCE_DIR}/tools")

# Device drivers and simulators keep their test targets in their own files.
foreach(part devices_can devices_robot devices_rfid devices_tls)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake OPTIONAL)
endforeach()

# libFuzzer targets for the protocol codecs: built when the compiler is Clang
# (cmake -DCMAKE_CXX_COMPILER=clang++ -DTLSBIM_BUILD_FUZZERS=ON), e.g.
#   build-fuzz/tests/fuzz_agilex_codec -max_total_time=30
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND TLSBIM_BUILD_FUZZERS)
  foreach(fuzzer fuzz_agilex_codec fuzz_tls_stream_codec)
    add_executable(${fuzzer} ${fuzzer}.cpp)
    target_link_libraries(${fuzzer} PRIVATE tlsbim::devices)
    target_compile_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address)
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address)
    tlsbim_target_defaults(${fuzzer})
  endforeach()
  # The scan-file readers, one target per format (docs/fuzzing.md).
  foreach(format pcd ply ptx xyz e57)
    add_executable(fuzz_read_${format} fuzz_point_files.cpp)
    target_link_libraries(fuzz_read_${format} PRIVATE tlsbim::common)
    target_compile_definitions(fuzz_read_${format} PRIVATE TLSBIM_FUZZ_EXTENSION=".${format}")
    target_compile_options(fuzz_read_${format} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_read_${format} PRIVATE -fsanitize=fuzzer,address,undefined)
    tlsbim_target_defaults(fuzz_read_${format})
  endforeach()
endif()
# Parsers of outside input (issue 15): a libFuzzer target each with Clang, and in every build
# a replay of the checked-in corpus under ctest (docs/fuzzing.md).
set(TLSBIM_OUTSIDE_INPUT_FUZZ_TARGETS
  journal "tlsbim::acquisition"
  session "tlsbim::acquisition"
  tags "tlsbim::acquisition"
  poses "tlsbim::evaluation"
  modbus_request "tlsbim::devices"
  scene "tlsbim::scene"
  station_config "tlsbim::acquisition"
  rfid_responder "tlsbim::simulators"
  robot_simulator "tlsbim::simulators"
  can_hub "tlsbim::devices"
  tls_stream_server "tlsbim::simulators")
while(TLSBIM_OUTSIDE_INPUT_FUZZ_TARGETS)
  list(POP_FRONT TLSBIM_OUTSIDE_INPUT_FUZZ_TARGETS target library)
  string(TOUPPER ${target} define)
  add_executable(fuzz_replay_${target} fuzz_outside_input.cpp fuzz_replay_main.cpp)
  target_link_libraries(fuzz_replay_${target} PRIVATE ${library})
  target_compile_definitions(fuzz_replay_${target} PRIVATE TLSBIM_FUZZ_${define}=1)
  tlsbim_target_defaults(fuzz_replay_${target})
  add_test(NAME FuzzCorpus.${target} COMMAND fuzz_replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(FuzzCorpus.${target} PROPERTIES ENVIRONMENT "TMPDIR=${TLSBIM_TEST_TMP}" FIXTURES_REQUIRED test_scratch)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND TLSBIM_BUILD_FUZZERS)
    add_executable(fuzz_${target} fuzz_outside_input.cpp)
    target_link_libraries(fuzz_${target} PRIVATE ${library})
    target_compile_definitions(fuzz_${target} PRIVATE TLSBIM_FUZZ_${define}=1)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    tlsbim_target_defaults(fuzz_${target})
  endif()
endwhile()

tlsbim_test(test_registration
  SOURCES test_registration.cpp test_registration_accuracy.cpp test_scan_conditioning.cpp
  DEPS tlsbim::registration tlsbim::evaluation tlsbim::simulators tlsbim::common)
add_dependencies(test_registration tlsbim)
# Issue 10: noisy, sparse and dense data, trap scenes, seeds; register, merge and model.
tlsbim_test(test_robustness
  SOURCES test_robustness.cpp
  DEPS tlsbim::registration tlsbim::processing tlsbim::evaluation tlsbim::simulators tlsbim::common)

# The scanning session through the devices: tlsbim scan against in-process simulators.
tlsbim_test(test_acquisition
  SOURCES test_acquisition.cpp test_retry.cpp
  DEPS tlsbim::acquisition tlsbim::devices tlsbim::common)
tlsbim_test(test_scan_session
  SOURCES test_scan_session.cpp
  DEPS tlsbim::acquisition tlsbim::simulators tlsbim::devices tlsbim::common)
add_dependencies(test_scan_session tlsbim)

# Issue 15: the same scenarios in this process on one VirtualClock, through apps/'s device
# factory and scan localiser (compiled in: apps/ is one executable).
tlsbim_test(test_session_virtual_time
  SOURCES test_session_virtual_time.cpp ../apps/src/device_factory.cpp ../apps/src/station_from_scene.cpp ../apps/src/scan_localiser.cpp
  DEPS tlsbim::acquisition tlsbim::simulators tlsbim::devices tlsbim::registration tlsbim::scene tlsbim::common)

# Issue 11: scan files in (PCD, PLY, PTX, XYZ, E57) and E57 out; PCL writes the files of
# "another writer", web-e57 (npm, under node; scripts/setup.sh installs it into
# build/npm) reads ours. The E57 tests fail, not skip, when node or web-e57 is missing.
tlsbim_test(test_point_files
  SOURCES test_e57.cpp test_point_formats.cpp test_import.cpp
  DEPS tlsbim::acquisition tlsbim::common ${PCL_LIBRARIES})
target_include_directories(test_point_files SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_point_files PRIVATE ${PCL_DEFINITIONS}
  TLSBIM_NODE="${TLSBIM_NODE_EXECUTABLE}"
  TLSBIM_WEB_E57="${CMAKE_BINARY_DIR}/npm/node_modules/web-e57"
  TLSBIM_TEST_TOOLS="${CMAKE_CURRENT_SOURCE_DIR}/tools")

# Issue 14: model.ifc read back by two independent readers. web-ifc (npm, under node;
# scripts/setup.sh installs it into build/npm) and IFC++ (Debian's libifcplusplus-dev), which
# tools/ifcpp_read.cpp drives in its own process. The tests fail, not skip, when either is missing.
find_library(TLSBIM_IFCPP_LIBRARY IfcPlusPlus PATHS /usr/lib /usr/lib/ifcplusplus)
find_path(TLSBIM_IFCPP_INCLUDE ifcpp/reader/ReaderSTEP.h)
if(NOT TLSBIM_IFCPP_LIBRARY OR NOT TLSBIM_IFCPP_INCLUDE)
  message(FATAL_ERROR "IFC++ (libifcplusplus-dev) is missing: run scripts/setup.sh")
endif()
add_executable(ifcpp_read tools/ifcpp_read.cpp)
target_include_directories(ifcpp_read SYSTEM PRIVATE ${TLSBIM_IFCPP_INCLUDE}/ifcpp)
target_link_libraries(ifcpp_read PRIVATE ${TLSBIM_IFCPP_LIBRARY})
set_target_properties(ifcpp_read PROPERTIES BUILD_RPATH /usr/lib/ifcplusplus CXX_STANDARD 17)
function(tlsbim_ifc_readers target)
  add_dependencies(${target} ifcpp_read)
  target_compile_definitions(${target} PRIVATE
    TLSBIM_NODE="${TLSBIM_NODE_EXECUTABLE}"
    TLSBIM_WEB_IFC="${CMAKE_BINARY_DIR}/npm/node_modules/web-ifc"
    TLSBIM_IFCPP_READ="$<TARGET_FILE:ifcpp_read>"
    TLSBIM_TEST_TOOLS="${CMAKE_CURRENT_SOURCE_DIR}/tools")
endfunction()
tlsbim_test(test_ifc
  SOURCES test_ifc.cpp
  DEPS tlsbim::processing)
target_compile_definitions(test_cli PRIVATE TLSBIM_CHROMIUM="${TLSBIM_CHROMIUM_EXECUTABLE}")
foreach(target test_ifc test_structure_accuracy test_furniture test_cli)
  tlsbim_ifc_readers(${target})
endforeach()
