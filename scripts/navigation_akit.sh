#!/usr/bin/env bash
# Dead-reckoning drift on A-KIT (issue 41, item 1): the estimates of dvl_infer on trajectory 7
# (full on its first 100 s, the baseline on its first 25 s), then dvl_navigate on trajectories
# 1-10 with them and the recorded DVL, into docs/results/navigation/ (navigation.json, .md, the
# estimates, and tracks_Trajectory9.png by scripts/plot_navigation.py).
#   scripts/navigation_akit.sh      (DVLINIT_AKIT_DIR or ../shared/data/akit; the build of setup.sh)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$here/build}/bin"
akit="${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}"
cd "$here"
res=docs/results/navigation
"$bin/dvl_infer" --data "$akit" --sensor akit --calib 7 --calib-window-s 100 --out "$res/estimates/full" > /dev/null
"$bin/dvl_infer" --data "$akit" --sensor akit --calib 7 --method baseline --out "$res/estimates/baseline" > /dev/null
"$bin/dvl_navigate" --data "$akit" --trajectories 1-10 \
  --estimate "full=$res/estimates/full/estimate.json,baseline=$res/estimates/baseline/estimate.json" \
  --out "$res" > /dev/null
/usr/bin/python3 scripts/plot_navigation.py "$res/navigation.json" 9 "$res/tracks_Trajectory9.png"
