#!/usr/bin/env bash
# Packs the public training split (A-KIT trajectories 1, 3, 4, 5, 6) and trains
# both networks with the default configs, then copies the exported models into
# models/pretrained/ with their checksums.
#   scripts/train_all.sh [DATA_DIR] [RUN_DIR]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="${1:-${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}}"
runs="${2:-$here/runs/train_all}"
bin="${BUILD_DIR:-$here/build}/bin"
threads="${THREADS:-$(nproc)}"
mkdir -p "$runs"
"$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --out "$runs/resalign.h5"
"$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --out "$runs/dcnet.h5"
/usr/bin/time -f "train_resalign: %e s wall" "$bin/train_resalign" --config "$here/configs/train_resalign.toml" \
  --data "$runs/resalign.h5" --out "$runs/resalign" --threads "$threads"
/usr/bin/time -f "train_dcnet: %e s wall" "$bin/train_dcnet" --config "$here/configs/train_dcnet.toml" \
  --data "$runs/dcnet.h5" --out "$runs/dcnet" --threads "$threads"
mkdir -p "$here/models/pretrained"
cp "$runs/resalign/resalignnet.pt" "$here/models/pretrained/resalignnet.pt"
cp "$runs/dcnet/dcnet.pt" "$here/models/pretrained/dcnet.pt"
(cd "$here/models/pretrained" && sha256sum resalignnet.pt dcnet.pt | tee SHA256SUMS)
