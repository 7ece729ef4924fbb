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
"$bin/dvl_benchmark" --data "$akit" --sensor akit --sweep-window-s 5,10,25,50,100 --consistency-draws 100 \
  --out "$res/public_split" --quiet
rm -f "$res/public_split/consistency_records.csv"  # for numpy, not for the docs (as below)
$py scripts/plot_report.py "$res/public_split"
# The estimate a user gets (dvl_infer's default): the installation posterior, every row applied with
# each evaluation log's own terms; public_split above keeps the seed paper's protocol (Tables II, III).
"$bin/dvl_benchmark" --data "$akit" --sensor akit --install auto --sweep-window-s 5,10,25,50,100 \
  --out "$res/public_split_auto" --quiet
$py scripts/plot_report.py "$res/public_split_auto"
"$bin/dvl_align_eval" --data "$akit" --sensor akit --out "$res/align_eval" > /dev/null
"$bin/dvl_align_eval" --data "$akit" --sensor akit --install "$res/install/install.json" --models models/pretrained/install \
  --out "$res/align_eval_install" > /dev/null
"$bin/dvl_benchmark" --data "$akit" --sensor akit --install "$res/install/install.json" --models models/pretrained/install \
  --out "$res/install" --quiet
scripts/families.sh "$here/runs/families" > /dev/null
mkdir -p "$res/families"
cp "$here/runs/families/families.md" "$here/runs/families/families.json" "$res/families/"
for f in "$here"/runs/families/*/*/report.md; do
  rel="${f#"$here"/runs/families/}"
  mkdir -p "$res/families/$(dirname "$rel")"
  cp "$f" "$res/families/$rel"
done
# Are the sigmas right (dvl_consistency, PROTOCOL section 5a): the truth drawn from each profile's
# ranges; the simulated vehicles a and b name no profile (generic, the noise from the window).
fam="$here/runs/families/data"
consistency() {  # name, draws, dvl_consistency arguments...
  local name="$1" draws="$2"
  shift 2
  echo "results: consistency $name" >&2
  "$bin/dvl_consistency" "$@" --draws "$draws" --repeats 2 --seed 7 --quiet --out "$res/consistency/$name"
  for c in "$res/consistency/$name"/consistency.json "$res/consistency/$name"/len_*/consistency.json; do
    [ -f "$c" ] && $py scripts/plot_consistency.py "$c" > /dev/null
  done
  [ -f "$res/consistency/$name/lengths.json" ] && $py scripts/plot_lengths.py "$res/consistency/$name/lengths.json"
  # 10 MB each: the tool writes them for numpy, not for the docs
  rm -f "$res/consistency/$name"/records.csv "$res/consistency/$name"/len_*/records.csv
}
consistency sim_default 400 --data "$fam/sim_default" --windows 1 --title "simulated default, window 1"
consistency akit 100 --data "$akit" --sensor akit --windows 2,7,10 \
  --title "A-KIT windows 2, 7, 10 (first 25 s)"
consistency akit_window10 100 --data "$akit" --sensor akit --windows 10 \
  --title "A-KIT window 10, the other roles' calibration (first 25 s)"
consistency sim_vehicle_a 200 --data "$fam/sim_vehicle_a" --sensor generic --draw-sensor simulated \
  --windows 1 --title "simulated vehicle a, no profile (generic)"
consistency sim_vehicle_b 200 --data "$fam/sim_vehicle_b" --sensor generic --draw-sensor simulated \
  --windows 1 --title "simulated vehicle b, no profile (generic)"
# The installation posterior at every length and manoeuvre (PROTOCOL section 4c): the five
# scenarios turning in a current fixed in the world (straight, lawnmower, square, dive-and-turn
# judged), the time offset and lever arm drawn from the prior; with the profile, and with none.
consistency sim_current_lengths 100 --data "$fam/sim_current" --sensor simulated --windows 1,2,4,5 \
  --window-s 25,100,300 --draw-install --title "simulated in a 0.3 m/s world current"
consistency sim_current_generic 100 --data "$fam/sim_current" --sensor generic \
  --draw-sensor simulated --windows 1,2,4,5 --window-s 25,100,300 --draw-install \
  --title "simulated in a 0.3 m/s world current, no profile (generic)"
consistency akit_lengths 100 --data "$akit" --sensor akit --windows 2,7,10 --window-s 25,50,100 \
  --title "A-KIT windows 2, 7, 10"
$py scripts/consistency_table.py "$res" > /dev/null  # consistency/summary.md: every family
# The seed paper as published beside ours, and the window sweep with each length's networks.
$py scripts/seed_study.py --data "$akit" > /dev/null
echo "results: regenerated $res" >&2
