#!/usr/bin/env bash
# The main job: set up what is missing, then run dvl_benchmark on A-KIT when a
# data folder is given (DVLINIT_AKIT_DIR, or ../shared/data/akit when it exists),
# otherwise on an embedded default made by dvl_simulate; print the table and
# write the report (default: runs/report). Extra arguments go to dvl_benchmark.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh" >&2
bin="$build_dir/bin"
out="${OUT:-$here/runs/report}"
mkdir -p "$(dirname "$out")"

if [ -z "${DVLINIT_AKIT_DIR:-}" ] && [ -d "$here/../shared/data/akit" ]; then
  DVLINIT_AKIT_DIR="$(cd "$here/../shared/data/akit" && pwd)"
fi
args=()
if [ -n "${DVLINIT_AKIT_DIR:-}" ]; then
  echo "run: A-KIT data from $DVLINIT_AKIT_DIR (public split: calibration 7, evaluation 2,8,9,10)" >&2
  data="$DVLINIT_AKIT_DIR"
  # The A-KIT folders name no sensor profile: the recorded DVL's is configs/sensors/akit.toml.
  args+=(--sensor akit)
else
  data="$here/runs/simulated"
  echo "run: no A-KIT folder given; simulating the embedded default into $data" >&2
  "$bin/dvl_simulate" --all-scenarios --seed 1 --out "$data" >&2
  # Trajectory 1 is the straight run (calibration), 2-5 the manoeuvres.
  args+=(--calib 1 --eval 2,3,4,5)
fi
"$bin/dvl_benchmark" --data "$data" --out "$out" --sweep-window-s 5,10,25,50,100 --consistency-draws 100 \
  "${args[@]}" "$@"
/usr/bin/python3 "$here/scripts/plot_report.py" "$out" >&2
echo "run: report and plots in $out" >&2
