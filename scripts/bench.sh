#!/usr/bin/env bash
# The benchmark suite: the six figures of docs/PERFORMANCE.md, dvlinit
# against the Python PyTorch reference (Debian's python3-torch, the same LibTorch),
# measured in one run, interleaved, median of repeats; writes bench/results.json
# (atomically) and prints the table. Needs a build (scripts/setup.sh).
#   scripts/bench.sh                 # full run (20-50 min on 2 cores, depending on the load)
#   scripts/bench.sh --quick         # short run (a few minutes; small packs, 1 repeat)
#   scripts/bench.sh --only latency,infer --repeats 5
#   BUILD_DIR=build-perf DVLINIT_AKIT_DIR=/path/to/akit scripts/bench.sh
# Options: /usr/bin/python3 bench/run_bench.py --help
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export BUILD_DIR="${BUILD_DIR:-$here/build}"
if [ -z "${DVLINIT_AKIT_DIR:-}" ] && [ -d "$here/../shared/data/akit" ]; then
  export DVLINIT_AKIT_DIR="$here/../shared/data/akit"
fi
for tool in /usr/bin/python3 /usr/bin/time; do
  [ -x "$tool" ] || { echo "bench: $tool is missing; run scripts/setup.sh" >&2; exit 1; }
done
# The benchmark programs are not part of the default build (bench/CMakeLists.txt).
cmake --build "$BUILD_DIR" -j "$(nproc)" --target dvlinit_benchmarks >&2
exec /usr/bin/python3 "$here/bench/run_bench.py" "$@"
