#!/usr/bin/env bash
# Rewrites the seed corpus of fuzz_pack (corpus/pack/*.h5): small valid packs
# written by dvl_pack from a short simulated trajectory (dvl_simulate), each with
# its digest in the HDF5 user block (PROTOCOL section 6). The nodigest_*.h5 seeds
# are the same packs as dvl_pack wrote them before the digest (2026-12-22), kept
# so that the fuzzer also mutates packs read through the sandbox. Run it
# by hand after a change of the pack layout, with a build that has both tools:
#   tests/fuzz/make_pack_seeds.sh build/bin
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bin="${1:?usage: make_pack_seeds.sh BIN_DIR (with dvl_simulate and dvl_pack)}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
out="$here/corpus/pack"
mkdir -p "$out"
"$bin/dvl_simulate" --duration-s 8 --out "$tmp/sim" 2>/dev/null
pack() { "$bin/dvl_pack" --data "$tmp/sim" --trajectories 1 --exclude-etcs "" "$@" 2>/dev/null; }
# 2 windows of 4 samples, 1 draw; 3 windows of 3 samples per draw, 2 draws, with
# /meta/align_perturb_deg; and 5 windows of 2 samples from the GT base velocity.
pack --kind resalign --window-s 4 --stride-s 4 --draws-per-trajectory 1 --seed 1 --out "$out/resalign_n2_w4.h5"
pack --kind dcnet --window-s 3 --stride-s 2 --draws-per-trajectory 2 --seed 3 --out "$out/dcnet_n6_w3.h5"
pack --kind resalign --base gt --window-s 2 --stride-s 1.5 --draws-per-trajectory 1 --seed 5 --out "$out/gt_n4_w2.h5"
ls -l "$out"
