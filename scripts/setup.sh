#!/usr/bin/env bash
# Installs every Debian package dvlinit needs (build, tests, plots, Python
# interop), then configures and builds Release into build/. Idempotent: when the
# packages are there and the build is current it takes seconds.
#   scripts/setup.sh            # packages + build
#   BUILD_DIR=... scripts/setup.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"

packages=(
  build-essential cmake pkg-config git time bc clang-format
  # a compiler cache and a faster generator (issue 37; cmake/dvlinitBuildSpeed.cmake)
  ccache ninja-build
  libtorch-dev libgloo-dev libeigen3-dev libcli11-dev libspdlog-dev libhdf5-dev catch2
  libtomlplusplus-dev nlohmann-json3-dev libssl-dev
  libopenblas0-openmp
  python3-torch python3-numpy python3-h5py python3-matplotlib
  # the Python module (python/, import dvlinit) for Debian's /usr/bin/python3
  pybind11-dev python3-dev
  # ROS 1 bags without ROS (../shared/ROS1_BAGS.md: rosbag/bag.h needs ROS 2's pluginlib headers)
  librosbag-storage-dev libgeometry-msgs-dev libnav-msgs-dev libsensor-msgs-dev libtf2-msgs-dev
  pluginlib-dev librcpputils-dev libament-index-cpp-dev
  python3-rosbag python3-geometry-msgs python3-nav-msgs python3-sensor-msgs python3-tf2-msgs
  # ROS 2 logs without ROS 2 (logs/ros2, ../shared/ROS2_LOGS.md); Node for the interop tests
  libzstd-dev liblz4-dev libsqlite3-dev libyaml-cpp-dev libfastcdr-dev nodejs npm
)

missing=()
for p in "${packages[@]}"; do
  # npm: Debian's package, unless the installed nodejs brings its own (NodeSource's does, and
  # Debian's npm would then conflict with it).
  if [ "$p" = npm ] && command -v npm >/dev/null; then continue; fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

# Foxglove's MCAP and CDR libraries for the ROS 2 interop tests (tests/node, pinned by its
# package-lock.json): npm ci when node_modules is missing or older than the lock file.
node_dir="$here/tests/node"
if [ ! -f "$node_dir/node_modules/.package-lock.json" ] ||
  [ "$node_dir/package-lock.json" -nt "$node_dir/node_modules/.package-lock.json" ]; then
  echo "setup: npm ci in tests/node"
  (cd "$node_dir" && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "setup: npm ci in tests/node failed: the ROS 2 interop test (ros2_node_readback) will be skipped" >&2
fi

jobs="$(nproc)"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  # Ninja where installed (a build folder keeps the generator it was made with).
  generator=()
  if command -v ninja >/dev/null; then generator=(-G Ninja); fi
  cmake -S "$here" -B "$build_dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build_dir" -j "$jobs"
echo "setup: built into $build_dir/bin"
