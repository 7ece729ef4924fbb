#!/usr/bin/env bash
# Process time of reading, noising and running the baseline on all 10 A-KIT
# trajectories x 5 ETCs x 5 repeats (target < 2 s).
#   scripts/bench_baseline.sh [DATA_DIR]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="${1:-${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}}"
bin="${BUILD_DIR:-$here/build}/bin"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for i in 1 2 3; do
  /usr/bin/time -f "%U %S %e" -o "$out/time.$i" "$bin/dvl_benchmark" --data "$data" --calib 7 --eval 1-10 \
    --methods baseline --repeats 5 --out "$out/report" --quiet 2> /dev/null
done
for i in 1 2 3; do
  read -r user sys wall < "$out/time.$i"
  echo "run $i: process time $(echo "$user + $sys" | bc) s (user $user, sys $sys), wall $wall s"
done
echo "target: process time < 2 s"
