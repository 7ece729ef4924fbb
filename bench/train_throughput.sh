#!/usr/bin/env bash
# Training throughput of ResAlignNet (W = 25), dvlinit against the Python PyTorch
# reference (bench/train_python.py), side by side on the same pack, batch and
# thread count. Prints both and their ratio (> 1: dvlinit is faster).
#   bench/train_throughput.sh [PACK.h5] [BATCH] [THREADS] [SAMPLES]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$here/build}/bin"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
pack="${1:-}"
batch="${2:-64}"
threads="${3:-2}"
samples="${4:-12800}"
if [ -z "$pack" ]; then
  pack="$tmp/resalign.h5"
  "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" \
    --data "${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}" --out "$pack" 2> /dev/null
fi
# dvlinit: one epoch over `samples` training windows (validation excluded from the rate).
total=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['inputs'].shape[0])" "$pack")
frac=$(echo "scale=6; $samples / ($total * 0.8)" | bc)
"$bin/train_resalign" --config "$here/configs/train_resalign.toml" --data "$pack" --out "$tmp/run" --epochs 1 \
  --max-epoch-fraction "$frac" --batch-size "$batch" --threads "$threads" 2> "$tmp/cpp.log"
cpp=$(tail -1 "$tmp/run/metrics.csv" | awk -F, '{print $NF}')
py=$(/usr/bin/python3 "$here/bench/train_python.py" "$pack" --batch "$batch" --threads "$threads" --samples "$samples" \
  | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['samples_per_s'])")
ratio=$(echo "scale=3; $cpp / $py" | bc)
echo "{\"batch\": $batch, \"threads\": $threads, \"dvlinit_samples_per_s\": $cpp, \"python_samples_per_s\": $py, \"train_ratio_vs_python\": $ratio}"
