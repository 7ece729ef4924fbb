#!/usr/bin/env bash
# The data families of the truthfulness targets, each run through dvl_benchmark the same way, and
# a summary of the targets per family (families.md, families.json):
#   public_split     A-KIT, calibration 7 (first 25 s), evaluation 2, 8, 9, 10, configs/etc_paper.toml
#   sim_default      what scripts/run.sh shows without data: dvl_simulate --all-scenarios --seed 1,
#                    calibration 1, evaluation 2-5
#   sim_vehicle_a/b  two simulated vehicles of settings no training used (slow with a lever arm, a
#                    time offset and noise; fast with a current and attitude motion)
#   sim_current      the five scenarios in a 0.3 m/s current fixed in the world, 600 s each (its
#                    turns move the body-frame velocity: the installation posterior's families;
#                    judged by dvl_consistency in scripts/results.sh)
#   akit_other_roles A-KIT trajectories in other roles (calibration 10, evaluation 2, 7, 8, 9): we
#                    have no other A-KIT recording, so this stands in for one; a check only
# each with configs/etc_paper.toml and configs/etc_check.toml (negative angles and scales).
#   scripts/families.sh [OUT_DIR] [extra dvl_benchmark arguments...]
# FAMILIES_DATA_ONLY=1: only simulate the families' data into OUT_DIR/data (scripts/seed_study.py).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$here/runs/families}"
shift || true
bin="${BUILD_DIR:-$here/build}/bin"
akit="${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}"
mkdir -p "$out/data"
sim() {  # name, dvl_simulate arguments...
  local name="$1"
  shift
  [ -d "$out/data/$name" ] || "$bin/dvl_simulate" --all-scenarios "$@" --out "$out/data/$name" >/dev/null 2>&1
}
sim sim_default --seed 1
sim sim_vehicle_a --seed 7 --speed-mps 1.5 --lever-arm-m=1.2,0.2,0.4 --dvl-time-offset-s 0.8 --dvl-noise-std 0.01
sim sim_vehicle_b --seed 23 --speed-mps 2.6 --lever-arm-m=-0.5,0,0.8 --dvl-noise-std 0.003 --current-mps 0.1 \
  --attitude-osc-deg 1.5
sim sim_current --seed 3 --duration-s 600 --world-current-mps 0.3 --world-current-dir-deg 50
[ "${FAMILIES_DATA_ONLY:-0}" = 1 ] && exit 0
run() {  # family, table, dvl_benchmark arguments...
  local family="$1" table="$2"
  shift 2
  echo "families: $family with $table" >&2
  "$bin/dvl_benchmark" "$@" --etcs "$here/configs/etc_$table.toml" --out "$out/$family/$table" --quiet \
    "${extra[@]}" 2>/dev/null
}
extra=("$@")
for table in paper check; do
  if [ -d "$akit" ]; then
    run public_split "$table" --data "$akit" --sensor akit --consistency-draws 100
    run akit_other_roles "$table" --data "$akit" --sensor akit --calib 10 --eval 2,7,8,9 --consistency-draws 100
  fi
  for f in sim_default sim_vehicle_a sim_vehicle_b; do
    run "$f" "$table" --data "$out/data/$f" --calib 1 --eval 2,3,4,5 --consistency-draws 100
  done
done
/usr/bin/python3 "$here/scripts/families_summary.py" "$out"
