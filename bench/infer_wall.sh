#!/usr/bin/env bash
# Wall time of dvl_infer on 10 logs of 400 s (A-KIT trajectories 1-10), with the
# pretrained models: initialization from trajectory 7's first 25 s, then all 10
# corrected. Target: under 1 s. Three runs.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$here/build}/bin"
data="${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for i in 1 2 3; do
  /usr/bin/time -f "run $i: wall %e s, user %U s, sys %S s, peak RSS %M KB" \
    "$bin/dvl_infer" --calib 7 --data "$data" --apply 1,2,3,4,5,6,7,8,9,10 --out "$tmp/out" --threads "${THREADS:-1}" 2>&1 | grep '^run'
done
