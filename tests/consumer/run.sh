#!/usr/bin/env bash
# Installs the built project into a temporary prefix and checks that the package stands on its
# own:
#   1. no installed binary names the source or the build tree;
#   2. the shipped configs and models are in <prefix>/share/dvlinit, their checksums hold;
#   3. a downstream project builds against it with find_package(dvlinit) and runs (with the
#      Torch-side targets and the installed models too in a Torch build, whose outputs must be
#      Python's torch.jit.load of the same files to 1e-6: compare_models.py);
#   4. installed tools run from a folder outside both trees on their default configs and models;
#   5. without the data folder they fail naming where they looked, the flag and DVLINIT_DATA_DIR,
#      which then overrides the search.
# Usage: run.sh BUILD_DIR SOURCE_DIR WITH_TORCH (1 or 0)
set -euo pipefail
build_dir="$(cd "$1" && pwd -P)"
src_dir="$(cd "$2" && pwd -P)"
with_torch="$3"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tmp="$(cd "$(mktemp -d)" && pwd -P)"
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "consumer: FAIL: $*" >&2
  exit 1
}
unset DVLINIT_DATA_DIR
prefix="$tmp/prefix"
data="$prefix/share/dvlinit"
cmake --install "$build_dir" --prefix "$prefix" > "$tmp/install.log"

# 1. Stripped of their debug information (which names the sources in a debug build and is never
# read at run time), the installed binaries name neither tree.
for f in "$prefix"/bin/*; do
  strip -o "$tmp/stripped" "$f"
  for tree in "$src_dir" "$build_dir"; do
    if grep -q -a -F -- "$tree" "$tmp/stripped"; then
      fail "$f names $tree: $(strings "$tmp/stripped" | grep -F -- "$tree" | head -3 | tr '\n' ' ')"
    fi
  done
done
echo "consumer: no installed binary names $src_dir or $build_dir"

# 2. The data folder.
for f in configs/etc_paper.toml configs/sensors/akit.toml models/pretrained/resalignnet.pt \
  models/pretrained/dcnet.pt models/pretrained/SHA256SUMS models/pretrained/install/SHA256SUMS; do
  [ -f "$data/$f" ] || fail "$data/$f was not installed"
done
(cd "$data/models/pretrained" && sha256sum --quiet -c SHA256SUMS) || fail "$data/models/pretrained: SHA256SUMS"
(cd "$data/models/pretrained/install" && sha256sum --quiet -c SHA256SUMS) ||
  fail "$data/models/pretrained/install: SHA256SUMS"

# 3. A downstream project.
cmake -S "$here" -B "$tmp/build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release > "$tmp/configure.log" 2>&1 \
  || { cat "$tmp/configure.log"; fail "configuring the consumer project"; }
grep -q -F "dvlinit data folder: $data" "$tmp/configure.log" || fail "dvlinitConfig.cmake: dvlinit_DATA_DIR is not $data"
cmake --build "$tmp/build" > "$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "building the consumer project"; }
"$tmp/build/consumer"
skipped=""
if [ "$with_torch" = 1 ]; then
  DVLINIT_DATA_DIR="$data" "$tmp/build/consumer_neural"
  # The same numbers as Python: forward and predict of both installed models on one seeded input,
  # C++ (torch::jit::load) against /usr/bin/python3 (torch.jit.load) within 1e-6.
  mkdir "$tmp/compare"
  rc=0
  /usr/bin/python3 "$here/compare_models.py" "$tmp/build/consumer_neural" "$data" "$tmp/compare" || rc=$?
  if [ "$rc" = 77 ]; then
    skipped="the C++/Python comparison of the models (no torch for /usr/bin/python3)"
  elif [ "$rc" != 0 ]; then
    fail "the installed models give other numbers in C++ than in Python (compare_models.py)"
  fi
fi

# 4. Installed tools on their defaults, from a folder outside the source and build trees.
mkdir "$tmp/work"
cd "$tmp/work"
"$prefix/bin/dvl_simulate" --scenario straight --id 1 --seed 1 --duration-s 120 --out sim 2> sim.log ||
  { cat sim.log; fail "dvl_simulate"; }
bench=("$prefix/bin/dvl_benchmark" --data sim --calib 1 --eval 1 --repeats 1 --threads 1 --quiet)
methods=baseline
[ "$with_torch" = 1 ] && methods=baseline,full
"${bench[@]}" --methods "$methods" --out report 2> bench.log || { cat bench.log; fail "dvl_benchmark"; }
[ -f report/report.json ] || fail "dvl_benchmark wrote no report/report.json"
grep -q -F "\"$data/configs/etc_paper.toml\"" report/report.json ||
  fail "report/report.json: the ETC table is not the installed $data/configs/etc_paper.toml"
if [ "$with_torch" = 1 ]; then
  grep -q -F "\"$data/models/pretrained/resalignnet.pt\"" report/report.json ||
    fail "report/report.json: the models are not the installed ones"
  "$prefix/bin/dvl_infer" --calib sim/Trajectory1 --apply sim/Trajectory1 --threads 1 --out infer 2> infer.log ||
    { cat infer.log; fail "dvl_infer"; }
  [ -f infer/estimate.json ] && [ -f infer/Trajectory1_corrected.csv ] || fail "dvl_infer wrote no estimate and log"
  grep -q -F "\"$data/models/pretrained/dcnet.pt\"" infer/estimate.json ||
    fail "infer/estimate.json: the models are not the installed ones"
fi
echo "consumer: installed tools ran in $tmp/work on the installed defaults ($methods)"

# 4b. The installed Python package (Torch builds with pybind11): import dvlinit from this folder
# with PYTHONPATH at <prefix>/lib/python3/dist-packages, its models the installed ones, and its
# estimate dvl_infer's on the same window.
if [ "$with_torch" = 1 ] && [ -d "$build_dir/python/dvlinit" ]; then
  pkg="$prefix/lib/python3/dist-packages"
  [ -f "$pkg/dvlinit/__init__.py" ] || fail "$pkg/dvlinit/__init__.py was not installed"
  PYTHONPATH="$pkg" /usr/bin/python3 - "$data" "$pkg" <<'PYEOF' || fail "import dvlinit from the prefix"
import json, sys
import numpy as np
import dvlinit
data, pkg = sys.argv[1], sys.argv[2]
assert dvlinit.__file__.startswith(pkg), dvlinit.__file__
assert dvlinit.data_dir() == data, (dvlinit.data_dir(), data)
w = dvlinit.calibration_window("sim/Trajectory1")
est = dvlinit.initialize(w["v_b_ref"], w["v_d_meas"], w["rate_hz"], sensor=w["sensor"] or None)
assert est["models"]["resalignnet"]["file"] == data + "/models/pretrained/resalignnet.pt", est["models"]
cli = json.load(open("infer/estimate.json"))
assert np.abs(est["euler_deg"] - np.array(cli["euler_deg"])).max() < 1e-4, (est["euler_deg"], cli["euler_deg"])
assert est["covariance"].shape == (9, 9)
PYEOF
  echo "consumer: import dvlinit from $pkg: the installed models, dvl_infer's estimate"
fi

# 5. The data folder moved away: a clear error; DVLINIT_DATA_DIR names the new place.
mv "$data" "$tmp/moved"
if "${bench[@]}" --methods baseline --out report_missing 2> missing.log; then
  fail "dvl_benchmark ran without its data folder"
fi
for want in "--etcs" "$data" "DVLINIT_DATA_DIR"; do
  grep -q -F -- "$want" missing.log || { cat missing.log; fail "the error does not name '$want'"; }
done
DVLINIT_DATA_DIR="$tmp/moved" "${bench[@]}" --methods baseline --out report_env 2> env.log ||
  { cat env.log; fail "dvl_benchmark with DVLINIT_DATA_DIR"; }
grep -q -F "\"$tmp/moved/configs/etc_paper.toml\"" report_env/report.json ||
  fail "report_env/report.json: DVLINIT_DATA_DIR was not used"
echo "consumer: without the data folder the tools say where they looked; DVLINIT_DATA_DIR overrides"
if [ -n "$skipped" ]; then
  echo "consumer: SKIP: $skipped; everything else passed"
  exit 77
fi
