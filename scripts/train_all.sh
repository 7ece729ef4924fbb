#!/usr/bin/env bash
# Packs the public training split (A-KIT trajectories 1, 3, 4, 5, 6) with a fleet of 40 simulated
# vehicles, trains both networks with the default configs (a 1-sigma per output), then copies the
# exported models into models/pretrained/ with their checksums. The +install models
# (models/pretrained/install/) are trained on the recording alone, with the installation terms of
# trajectory 1 removed.
#   scripts/train_all.sh [DATA_DIR] [RUN_DIR]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="${1:-${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}}"
runs="${2:-$here/runs/train_all}"
bin="${BUILD_DIR:-$here/build}/bin"
threads="${THREADS:-$(nproc)}"
mkdir -p "$runs"
# The fleet at the recording's rate (A-KIT: one sample every 1.0025 s), seeded apart from every
# simulated evaluation default (dvl_simulate --all-scenarios --seed 1 uses seeds 2-6).
rm -rf "$runs/fleet"
"$bin/dvl_simulate" --fleet 40 --seed 101 --duration-s 401 --rate-hz 0.9975 --out "$runs/fleet"
"$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --fleet "$runs/fleet" --out "$runs/resalign.h5"
"$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --fleet "$runs/fleet" --out "$runs/dcnet.h5"
/usr/bin/time -f "train_resalign: %e s wall" "$bin/train_resalign" --config "$here/configs/train_resalign.toml" \
  --data "$runs/resalign.h5" --out "$runs/resalign" --threads "$threads"
/usr/bin/time -f "train_dcnet: %e s wall" "$bin/train_dcnet" --config "$here/configs/train_dcnet.toml" \
  --data "$runs/dcnet.h5" --out "$runs/dcnet" --threads "$threads"
mkdir -p "$here/models/pretrained"
cp "$runs/resalign/resalignnet.pt" "$here/models/pretrained/resalignnet.pt"
cp "$runs/dcnet/dcnet.pt" "$here/models/pretrained/dcnet.pt"
(cd "$here/models/pretrained" && sha256sum resalignnet.pt dcnet.pt | tee SHA256SUMS)

if [ "${TRAIN_INSTALL:-1}" = 1 ]; then
  inst="$here/models/pretrained/install"
  "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --install "$inst/install_traj1.json" \
    --out "$runs/resalign_install.h5"
  "$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --install "$inst/install_traj1.json" \
    --out "$runs/dcnet_install.h5"
  "$bin/train_resalign" --config "$here/configs/train_resalign.toml" --data "$runs/resalign_install.h5" \
    --out "$runs/resalign_install" --threads "$threads"
  "$bin/train_dcnet" --config "$here/configs/train_dcnet.toml" --data "$runs/dcnet_install.h5" \
    --out "$runs/dcnet_install" --threads "$threads"
  cp "$runs/resalign_install/resalignnet.pt" "$inst/resalignnet.pt"
  cp "$runs/dcnet_install/dcnet.pt" "$inst/dcnet.pt"
  (cd "$inst" && sha256sum resalignnet.pt dcnet.pt install_traj1.json | tee SHA256SUMS)
fi
