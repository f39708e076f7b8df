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
  libeigen3-dev libpcl-dev libembree-dev libopencv-dev libceres-dev libpng-dev libjpeg-dev
  libmodbus-dev libusb-1.0-0-dev libsqlite3-dev libtbb-dev libnanoflann-dev
  libxml2-dev libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  umockdev libumockdev-dev
  python3-open3d pcl-tools
  sqlite3
  libifcplusplus-dev chromium
)
# node runs the independent readers of the tests (web-e57 from the npm registry); a node
# already on the machine is used as it is.
command -v node > /dev/null || packages+=(nodejs npm)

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

# Independent readers for the tests, from the npm registry, pinned: web-e57 (E57), web-ifc (IFC).
# --no-save with one package at a time would prune the other: install both in one call when either is missing.
web_e57_version=1.2.0
web_ifc_version=0.0.81
if [[ ! -f "$build_dir/npm/node_modules/web-e57/package.json" || ! -f "$build_dir/npm/node_modules/web-ifc/package.json" ]] ||
   ! grep -q "\"version\": \"$web_e57_version\"" "$build_dir/npm/node_modules/web-e57/package.json" ||
   ! grep -q "\"version\": \"$web_ifc_version\"" "$build_dir/npm/node_modules/web-ifc/package.json"; then
  mkdir -p "$build_dir/npm"
  echo "setup.sh: installing web-e57@$web_e57_version and web-ifc@$web_ifc_version into $build_dir/npm"
  if ! npm install --prefix "$build_dir/npm" --no-audit --no-fund --no-save "web-e57@$web_e57_version" "web-ifc@$web_ifc_version" > "$build_dir/npm/install.log" 2>&1; then
    echo "setup.sh: npm could not install web-e57 and web-ifc (see $build_dir/npm/install.log); the E57 and IFC tests will fail until they are installed" >&2
  fi
fi

cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" -DBUILD_TESTING=ON -DTLSBIM_BUILD_BENCH=ON
cmake --build "$build_dir" --parallel "$(nproc)"
