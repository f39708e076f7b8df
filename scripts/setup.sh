#!/usr/bin/env bash
# Installs every Debian 12 package tlsbim needs (non-interactive, idempotent), then
# configures and builds into build/. Run as root on a fresh machine; re-running is cheap.
#   scripts/setup.sh            install + configure + build (tests and benchmarks included)
#   BUILD_DIR=... BUILD_TYPE=...  override the build folder / CMake build type
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
build_type="${BUILD_TYPE:-Release}"

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libpcl-dev libembree-dev libopencv-dev libceres-dev
  libmodbus-dev libusb-1.0-0-dev libsqlite3-dev libtbb-dev libnanoflann-dev
  libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  umockdev libumockdev-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]]; then
    echo "setup.sh: these packages are missing and installing them needs root: ${missing[*]}" >&2
    exit 1
  fi
  echo "setup.sh: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${packages[@]}"
else
  echo "setup.sh: all ${#packages[@]} packages present"
fi

cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" -DBUILD_TESTING=ON -DTLSBIM_BUILD_BENCH=ON
cmake --build "$build_dir" --parallel "$(nproc)"
