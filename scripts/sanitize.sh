#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer over the device, protocol-codec, acquisition,
# scan-session and CLI tests (issue 15): builds their test programs and the `tlsbim` binary in
# build-asan (gcc as it is) and runs them; any finding fails the run. The sessions are the
# in-process ones on the virtual clock (test_session_virtual_time: the simulators, the real
# drivers, the orchestrator and the scan localiser). The CLI tests are those of the command
# line itself (flags, help, errors, `sim` on its endpoints, `scan-sim`, one small demo); the
# three long demos (every built-in scene, the E57 round trip, two inventory rounds) would take
# CI past its 30 minutes sanitized (about 6.7 times slower) and run with the preset:
# `cmake --preset asan && cmake --build build-asan && ctest --preset asan`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ASAN_BUILD_DIR:-$root/build-asan}"
# -O1 -g1: a third less build time than RelWithDebInfo (332 s against ~510 s on 2 cores), the
# same test time, and still file:line in every report.
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1" -DCMAKE_C_FLAGS="-O1 -g1" \
  -DTLSBIM_SANITIZE=ON -DTLSBIM_BUILD_BENCH=OFF > /dev/null
targets=(test_devices_can test_rfid test_rfid_usb test_devices_robot test_devices_tls test_acquisition test_session_virtual_time
  test_cli tlsbim)
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
suites="CanChannel|SocketCan|VirtualCanChannel|VirtualCanHub|RfidCodec|RfidCommands|RfidCrc|RfidDriver|RfidField|RfidSerial|RfidTcp"
suites+="|RfidUsb|RfidUsbEmulated|AgilexCodec|RobotOverCan|ModbusRequest|TlsModbusConformance|TlsRegisterMap|TlsStreamCodec"
suites+="|TlsUnitTest|Cases/StationConfigErrors|FailureClass|Journal|OdometryAnchor|SessionLock|StationConfig|VirtualClock|WithRetries"
suites+="|IsoHostResponder|VirtualTimeSession"
cli="HelpOnEveryCommand|GlobalFlagsGoBeforeOrAfterTheSubcommand|ScanWithABadConfigSaysWhichFileAndKey|ScenesListsTheBuiltInOnes"
cli+="|ImportErrorsAreOneLineAndLeaveNothing|BadSceneGivesOneLineAndNonZeroExit|SimulateScanWritesAPcdInTheScannerFrame"
cli+="|ModelNamesWhatIsMissing|SimServesEveryDeviceOnItsEndpoint|DemoWritesTheSessionLayout"
# umockdev's LD_PRELOAD comes before libasan in test_rfid_usb: the link-order check is off.
export ASAN_OPTIONS="verify_asan_link_order=0:detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$build" -R "^(($suites)\.|Cli\.($cli)$)" --no-tests=error --output-on-failure --parallel "$(nproc)" --timeout 900
