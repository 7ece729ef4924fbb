#!/usr/bin/env bash
# Sets up (packages + Release build), then runs every test with ctest.
# Tests that need the A-KIT data read DVLINIT_AKIT_DIR; it defaults to
# ../shared/data/akit next to the checkout when that exists. Without it those
# tests are skipped with a visible message.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh"
if [ -z "${DVLINIT_AKIT_DIR:-}" ] && [ -d "$here/../shared/data/akit" ]; then
  export DVLINIT_AKIT_DIR="$(cd "$here/../shared/data/akit" && pwd)"
fi
if [ -n "${DVLINIT_AKIT_DIR:-}" ]; then
  echo "test: A-KIT data from $DVLINIT_AKIT_DIR"
else
  echo "test: DVLINIT_AKIT_DIR is not set and ../shared/data/akit does not exist: tests that need real data will be SKIPPED"
fi
cd "$build_dir"
ctest --output-on-failure -j "$(nproc)" "$@"
