#!/usr/bin/env bash
# Sets up (packages + Release build), then runs every test with ctest.
# Tests that need the A-KIT data read DVLINIT_AKIT_DIR; it defaults to
# ../shared/data/akit next to the checkout when that exists. Without it those
# tests show as Skipped in ctest (exit 77, SKIP_RETURN_CODE); under CI=true they
# fail instead, as do tests whose Python packages (torch, h5py, rosbag) are missing, and any
# skip that tests/allowed_skips.txt does not allow fails the run (scripts/check_skips.py).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh"
# The sources match .clang-format (fails fast, before the tests).
"$here/scripts/format.sh" --check
# No function of the libraries and tools is over 100 lines.
python3 "$here/scripts/function_lengths.py"
# Includes point down only (docs/ARCHITECTURE.md).
python3 "$here/scripts/check_layers.py"
# Every marked figure of README.md and docs/ is what its result file gives (docs/results/README.md).
python3 "$here/scripts/docs_figures.py" --check
if [ -z "${DVLINIT_AKIT_DIR:-}" ] && [ -d "$here/../shared/data/akit" ]; then
  export DVLINIT_AKIT_DIR="$(cd "$here/../shared/data/akit" && pwd)"
fi
if [ -n "${DVLINIT_AKIT_DIR:-}" ]; then
  echo "test: A-KIT data from $DVLINIT_AKIT_DIR"
else
  if [ "${CI:-}" = true ] || [ "${CI:-}" = 1 ]; then
    echo "test: CI=$CI but DVLINIT_AKIT_DIR is not set and ../shared/data/akit does not exist: the tests that need real data will FAIL" >&2
  else
    echo "test: DVLINIT_AKIT_DIR is not set and ../shared/data/akit does not exist: tests that need real data will be Skipped"
  fi
fi
# ctest in folder $1 (stage $2, the rest its arguments), then the tests that did not run: listed,
# and under CI a failure for each that tests/allowed_skips.txt does not allow (issue 29).
run_ctest() {
  local dir="$1" stage="$2" rc=0 check=0 junit
  shift 2
  junit="$(mktemp --suffix=.xml)"
  (cd "$dir" && ctest --output-on-failure --output-junit "$junit" "$@") || rc=$?
  if [ -s "$junit" ]; then
    python3 "$here/scripts/check_skips.py" --stage "$stage" "$junit" || check=$?
  elif [ "$rc" -eq 0 ]; then
    echo "test: ctest wrote no JUnit file $junit; cannot check its skips" >&2
    check=2
  fi
  rm -f "$junit"
  [ "$rc" -ne 0 ] && return "$rc"
  return "$check"
}
run_ctest "$build_dir" main -j "$(nproc)" "$@"

# Then (DVLINIT_SANITIZE_TESTS=0 skips it; its duration is in docs/PERFORMANCE.md, "Build"):
# the libraries that do not link LibTorch, their tools and tests, built with AddressSanitizer and
# UBSan (scripts/sanitize_build.sh), and run.
if [ "${DVLINIT_SANITIZE_TESTS:-1}" = 1 ]; then
  san_dir="${SANITIZE_BUILD_DIR:-$here/build-sanitize}"
  "$here/scripts/sanitize_build.sh" "$san_dir"
  run_ctest "$san_dir" sanitize -j "$(nproc)" -E consumer_find_package
fi
