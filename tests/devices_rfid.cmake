# FEIG ISO-Host RFID: codec byte for byte, field model, driver against the simulator (pty and
# TCP), fault injection, USB "no device"; below, USB against a umockdev-emulated reader.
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

# USB transport against a FEIG reader emulated by umockdev (libusb-1.0 underneath, usbdevfs
# ioctls answered in-process; tests/test_rfid_usb.cpp). The binary must run under the umockdev
# preload library, so ctest starts it, and gtest's test listing, through umockdev-wrapper: the
# target's test launcher (CMake >= 3.29: TEST_LAUNCHER; before: CROSSCOMPILING_EMULATOR, which
# gtest_discover_tests and add_test prefix), initialised from the variable set around the call.
# Without umockdev a test that fails and names the packages stands in (scripts/setup.sh
# installs them), so a missing umockdev never passes as a skip.
if(TARGET PkgConfig::TLSBIM_UMOCKDEV AND TLSBIM_UMOCKDEV_WRAPPER)
  if(CMAKE_VERSION VERSION_GREATER_EQUAL 3.29)
    set(CMAKE_TEST_LAUNCHER "${TLSBIM_UMOCKDEV_WRAPPER}")
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR "${TLSBIM_UMOCKDEV_WRAPPER}")
  endif()
  tlsbim_test(test_rfid_usb
    SOURCES test_rfid_usb.cpp
    DEPS tlsbim::devices PkgConfig::TLSBIM_UMOCKDEV)
  unset(CMAKE_TEST_LAUNCHER)
  unset(CMAKE_CROSSCOMPILING_EMULATOR)
else()
  add_test(NAME RfidUsbEmulated.UmockdevIsMissing
    COMMAND sh -c "echo 'umockdev-1.0 (>= 0.16) or umockdev-wrapper not found: install umockdev libumockdev-dev (scripts/setup.sh) and re-run cmake' >&2; exit 1")
endif()
