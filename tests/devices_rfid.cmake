# FEIG ISO-Host RFID: codec byte for byte, field model, driver against the simulator (pty and
# TCP), fault injection, USB "no device".
tlsbim_test(test_rfid
  SOURCES test_rfid_codec.cpp test_rfid_field.cpp test_rfid_driver.cpp
  DEPS tlsbim::simulators tlsbim::devices)

# libFuzzer target for the codec, Clang only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND TLSBIM_BUILD_FUZZERS)
  add_executable(fuzz_rfid_codec fuzz_rfid_codec.cpp)
  target_link_libraries(fuzz_rfid_codec PRIVATE tlsbim::devices)
  target_compile_options(fuzz_rfid_codec PRIVATE -fsanitize=fuzzer,address)
  target_link_options(fuzz_rfid_codec PRIVATE -fsanitize=fuzzer,address)
  tlsbim_target_defaults(fuzz_rfid_codec)
endif()
