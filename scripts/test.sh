#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite, then the device, codec, acquisition and CLI
# tests under the sanitizers (what .ci/run runs).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
ctest --test-dir "${BUILD_DIR:-$root/build}" --output-on-failure --parallel "$(nproc)" --timeout 900
# The device, codec and acquisition tests again under ASan + UBSan (docs/fuzzing.md).
"$root/scripts/sanitize.sh"
