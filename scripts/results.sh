#!/usr/bin/env bash
# Regenerates every committed report of docs/results/ with the commands its README lists
# (the A-KIT data at DVLINIT_AKIT_DIR or ../shared/data/akit, the build of scripts/setup.sh).
#   scripts/results.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$here/build}/bin"
akit="${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}"
res="$here/docs/results"
py=/usr/bin/python3
cd "$here"
"$bin/dvl_benchmark" --data "$akit" --sweep-window-s 5,10,25,50,100 --out "$res/public_split" --quiet
$py scripts/plot_report.py "$res/public_split"
"$bin/dvl_align_eval" --data "$akit" --out "$res/align_eval" > /dev/null
"$bin/dvl_align_eval" --data "$akit" --install "$res/install/install.json" --models models/pretrained/install \
  --out "$res/align_eval_install" > /dev/null
"$bin/dvl_benchmark" --data "$akit" --install "$res/install/install.json" --out "$res/install" --quiet
scripts/families.sh "$here/runs/families" > /dev/null
mkdir -p "$res/families"
cp "$here/runs/families/families.md" "$here/runs/families/families.json" "$res/families/"
for f in "$here"/runs/families/*/*/report.md; do
  rel="${f#"$here"/runs/families/}"
  mkdir -p "$res/families/$(dirname "$rel")"
  cp "$f" "$res/families/$rel"
done
echo "results: regenerated $res" >&2
