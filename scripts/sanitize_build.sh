#!/usr/bin/env bash
# The sanitizer stage's build (scripts/test.sh runs it, then its tests; scripts/build_times.py
# times it): the libraries that do not link LibTorch, built with AddressSanitizer and UBSan, and
# only the programs the tests run with what they link (the target dvlinit_test_targets), into
# BUILD_DIR. -O1 with line tables (-g1): what ASan's own documentation advises, enough for a
# symbolized report, and about half the compile time of -O2 -g. ccache and Ninja where installed,
# as the Release build.
#   scripts/sanitize_build.sh BUILD_DIR
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
san_dir="${1:?usage: sanitize_build.sh BUILD_DIR}"
generator=()
if [ ! -f "$san_dir/CMakeCache.txt" ] && command -v ninja >/dev/null; then generator=(-G Ninja); fi
cmake -S "$here" -B "$san_dir" "${generator[@]}" -DDVLINIT_WITH_TORCH=OFF -DDVLINIT_SANITIZE=ON \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG"
cmake --build "$san_dir" -j "$(nproc)" --target dvlinit_test_targets
