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
  libtorch-dev libgloo-dev libeigen3-dev libcli11-dev libspdlog-dev libhdf5-dev catch2
  libtomlplusplus-dev nlohmann-json3-dev libssl-dev
  libopenblas0-openmp
  python3-torch python3-numpy python3-h5py python3-matplotlib
  # ROS 1 bags without ROS (../shared/ROS1_BAGS.md: rosbag/bag.h needs ROS 2's pluginlib headers)
  librosbag-storage-dev libgeometry-msgs-dev libnav-msgs-dev libsensor-msgs-dev
  pluginlib-dev librcpputils-dev libament-index-cpp-dev
  python3-rosbag python3-geometry-msgs python3-nav-msgs python3-sensor-msgs
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

jobs="$(nproc)"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build_dir" -j "$jobs"
echo "setup: built into $build_dir/bin"
