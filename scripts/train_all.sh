#!/usr/bin/env bash
# Trains every shipped model and copies it into models/pretrained/ with its checksums.
#   scripts/train_all.sh [DATA_DIR] [RUN_DIR]
# PARTS (default "default install seed windows") picks what is trained:
#   default  ResAlignNet and DCNet at 25 s on the public training split (A-KIT trajectories 1, 3, 4,
#            5, 6) with a fleet of 40 simulated vehicles, a 1-sigma per output (models/pretrained/);
#   install  the same on the recording alone with the installation terms of trajectory 1 removed
#            (models/pretrained/install/);
#   windows  ResAlignNet as the default one at the shorter windows of WINDOWS (default "10 5" s):
#            models/pretrained/window_<W>s/ (dvl_benchmark --sweep-window-s takes them);
#   seed     the seed paper's ResAlignNet and DCNet at 25 s and at WINDOWS, on A-KIT alone, no sigma,
#            DCNet on the calibrated velocity of windows aligned by the seed ResAlignNet
#            (models/pretrained/seed/, seed/window_<W>s/; configs/train_seed_*.toml; SEED_WINDOWS
#            overrides "25 WINDOWS").
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
data="${1:-${DVLINIT_AKIT_DIR:-$here/../shared/data/akit}}"
runs="${2:-$here/runs/train_all}"
bin="${BUILD_DIR:-$here/build}/bin"
threads="${THREADS:-$(nproc)}"
parts=" ${PARTS:-default install seed windows} "
windows="${WINDOWS:-10 5}"
pre="$here/models/pretrained"
mkdir -p "$runs"
want() { [[ "$parts" == *" $1 "* ]]; }
# Checksums of a model folder's files, with the file names only.
sums() { (cd "$1" && shift && sha256sum "$@" | tee SHA256SUMS); }
# DCNet's heads on windows shorter than their default receptive field (8 samples for head 1).
dcnet_arch() { if [ "$1" -lt 8 ]; then echo --arch-head1-dilation 1 --arch-head1-layers 1 --arch-head2-layers 2; fi; }
train() {  # train KIND CONFIG PACK OUT [flags]
  local kind=$1 config=$2 pack=$3 out=$4
  shift 4
  /usr/bin/time -f "train_$kind $out: %e s wall" "$bin/train_$kind" --config "$config" --data "$pack" \
    --out "$out" --threads "$threads" "$@"
}

if want default || want windows; then
  # The fleet at the recording's rate (A-KIT: one sample every 1.0025 s), seeded apart from every
  # simulated evaluation default (dvl_simulate --all-scenarios --seed 1 uses seeds 2-6).
  rm -rf "$runs/fleet"
  "$bin/dvl_simulate" --fleet 40 --seed 101 --duration-s 401 --rate-hz 0.9975 --out "$runs/fleet"
fi

if want default; then
  "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --fleet "$runs/fleet" --out "$runs/resalign.h5"
  "$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --fleet "$runs/fleet" --out "$runs/dcnet.h5"
  train resalign "$here/configs/train_resalign.toml" "$runs/resalign.h5" "$runs/resalign"
  train dcnet "$here/configs/train_dcnet.toml" "$runs/dcnet.h5" "$runs/dcnet"
  cp "$runs/resalign/resalignnet.pt" "$pre/resalignnet.pt"
  cp "$runs/dcnet/dcnet.pt" "$pre/dcnet.pt"
  sums "$pre" resalignnet.pt dcnet.pt
fi

if want install; then
  inst="$pre/install"
  "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --install "$inst/install_traj1.json" \
    --out "$runs/resalign_install.h5"
  "$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --install "$inst/install_traj1.json" \
    --out "$runs/dcnet_install.h5"
  train resalign "$here/configs/train_resalign.toml" "$runs/resalign_install.h5" "$runs/resalign_install"
  train dcnet "$here/configs/train_dcnet.toml" "$runs/dcnet_install.h5" "$runs/dcnet_install"
  cp "$runs/resalign_install/resalignnet.pt" "$inst/resalignnet.pt"
  cp "$runs/dcnet_install/dcnet.pt" "$inst/dcnet.pt"
  sums "$inst" resalignnet.pt dcnet.pt install_traj1.json
fi

if want windows; then
  for w in $windows; do
    "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --fleet "$runs/fleet" \
      --window-s "$w" --out "$runs/resalign_w$w.h5"
    train resalign "$here/configs/train_resalign.toml" "$runs/resalign_w$w.h5" "$runs/resalign_w$w"
    mkdir -p "$pre/window_${w}s"
    cp "$runs/resalign_w$w/resalignnet.pt" "$pre/window_${w}s/resalignnet.pt"
    sums "$pre/window_${w}s" resalignnet.pt
  done
fi

if want seed; then
  for w in ${SEED_WINDOWS:-25 $windows}; do
    dst="$pre/seed"
    [ "$w" = 25 ] || dst="$pre/seed/window_${w}s"
    "$bin/dvl_pack" --config "$here/configs/pack_resalign.toml" --data "$data" --window-s "$w" \
      --out "$runs/seed_resalign_w$w.h5"
    train resalign "$here/configs/train_seed_resalign.toml" "$runs/seed_resalign_w$w.h5" "$runs/seed_resalign_w$w"
    "$bin/dvl_pack" --config "$here/configs/pack_dcnet.toml" --data "$data" --window-s "$w" \
      --align-model "$runs/seed_resalign_w$w/resalignnet.pt" --out "$runs/seed_dcnet_w$w.h5"
    # shellcheck disable=SC2046
    train dcnet "$here/configs/train_seed_dcnet.toml" "$runs/seed_dcnet_w$w.h5" "$runs/seed_dcnet_w$w" \
      $(dcnet_arch "$w")
    mkdir -p "$dst"
    cp "$runs/seed_resalign_w$w/resalignnet.pt" "$dst/resalignnet.pt"
    cp "$runs/seed_dcnet_w$w/dcnet.pt" "$dst/dcnet.pt"
    sums "$dst" resalignnet.pt dcnet.pt
  done
fi
