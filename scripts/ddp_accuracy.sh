#!/usr/bin/env bash
# Does data-parallel training give the model one process gives? ResAlignNet trained with the
# default config (12 epochs, global batch 64) on the public training split (A-KIT 1, 3, 4, 5, 6;
# no simulated fleet, to keep the run short), once by 1 process x batch 64 and once
# by 2 ranks x batch 32 (torchrun); 1 thread per process; both evaluated by dvl_align_eval on the
# public evaluation split (calibration trajectory 7, evaluation 2, 8, 9, 10). Prints a table of
# the alignment errors and the best validation losses, and writes RUN_DIR/ddp_accuracy.json.
#   scripts/ddp_accuracy.sh [DATA_DIR] [RUN_DIR]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="${1:-${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}}"
runs="${2:-$here/runs/ddp_accuracy}"
bin="${BUILD_DIR:-$here/build}/bin"
py=/usr/bin/python3
mkdir -p "$runs"
[ -f "$runs/resalign.h5" ] || "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" \
  --out "$runs/resalign.h5"
common=(--config "$here/configs/train_resalign.toml" --data "$runs/resalign.h5" --val-trajectories 6)
# A finished training is kept (delete RUN_DIR/one or RUN_DIR/two to train again).
if [ ! -f "$runs/one/resalignnet.pt" ]; then
  rm -rf "$runs/one"
  "$bin/train_resalign" "${common[@]}" --out "$runs/one" --batch-size 64 --threads 1
fi
if [ ! -f "$runs/two/resalignnet.pt" ]; then
  rm -rf "$runs/two" "$runs/torchrun"
  "$py" -m torch.distributed.run --no_python --nproc_per_node 2 -r 1 -t 1 --log_dir "$runs/torchrun" \
    "$bin/train_resalign" "${common[@]}" --out "$runs/two" --batch-size 32 --threads 1
fi
for r in one two; do
  # dvl_align_eval reads a models folder: the trained ResAlignNet beside the shipped DCNet.
  mkdir -p "$runs/$r/models"
  cp "$runs/$r/resalignnet.pt" "$runs/$r/models/"
  cp "$here/models/pretrained/dcnet.pt" "$runs/$r/models/"
  "$bin/dvl_align_eval" --data "$data" --models "$runs/$r/models" --out "$runs/$r/align_eval" > /dev/null
done
"$py" - "$runs" <<'PY'
import csv, json, os, sys
runs = sys.argv[1]
out = {}
for r, what in (("one", "1 process x batch 64"), ("two", "2 ranks x batch 32")):
    a = json.load(open(os.path.join(runs, r, "align_eval", "align_eval.json")))
    rows = list(csv.DictReader(open(os.path.join(runs, r, "metrics.csv"))))
    e = {"training": what, "best_val_loss": min(float(x["val_loss"]) for x in rows),
         "epochs": len(rows), "world_size": int(rows[-1].get("world_size", 1) or 1)}
    for part in ("calibration window", "evaluation windows"):
        m = a[part]["resalignnet"]
        e[part] = {k: m[k] for k in ("mae_roll_deg", "mae_pitch_deg", "mae_yaw_deg", "geodesic_deg")}
    out[r] = e
tmp = os.path.join(runs, "ddp_accuracy.json.tmp")
json.dump(out, open(tmp, "w"), indent=2)
os.replace(tmp, os.path.join(runs, "ddp_accuracy.json"))
print("| training | best val loss | part | roll MAE | pitch MAE | yaw MAE | geodesic |")
print("|---|---|---|---|---|---|---|")
for e in out.values():
    for part in ("calibration window", "evaluation windows"):
        m = e[part]
        print(f"| {e['training']} | {e['best_val_loss']:.5g} | {part} | {m['mae_roll_deg']:.3f} | "
              f"{m['mae_pitch_deg']:.3f} | {m['mae_yaw_deg']:.3f} | {m['geodesic_deg']:.3f} |")
PY
