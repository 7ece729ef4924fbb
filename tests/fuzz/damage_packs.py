#!/usr/bin/env python3
"""Damaged packs, one flipped byte each: what the pack reader says of them, with and without its
verification (PROTOCOL section 6: the digest in the user block, the sandboxed first read).

  /usr/bin/python3 tests/fuzz/damage_packs.py --bin-dir build/bin [--n 60] [--seed 1]

Writes one pack with dvl_pack (a 120 s simulated trajectory from dvl_simulate, 2 draws of 10 s
windows; or --pack FILE), then N copies with one byte at a random offset after the user block
XORed with a random non-zero value (seeded), and reads each with fuzz_pack_replay (the fuzz
target's read_pack, DVLINIT_FUZZ_VERBOSE=1) twice: as the tools do, and as with --no-verify
(DVLINIT_FUZZ_PACK_NO_VERIFY=1). Each read is one of: "digest" (the digest mismatch, before
libhdf5), "sandbox" (the sandboxed child crashed or passed a limit), "error" (another clear
error: libhdf5's checksums, the schema), "accepted" (read without an error: the damage went
unseen) or "crash" (the reading process itself died: a finding). Prints a table and, with
--json FILE, the counts. Standard library only."""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

USER_BLOCK = 512


def make_pack(bin_dir: Path, tmp: Path) -> Path:
    sim, pack = tmp / "sim", tmp / "pack.h5"
    subprocess.run([str(bin_dir / "dvl_simulate"), "--duration-s", "120", "--out", str(sim)],
                   check=True, capture_output=True)
    subprocess.run([str(bin_dir / "dvl_pack"), "--data", str(sim), "--trajectories", "1",
                    "--exclude-etcs", "", "--window-s", "10", "--stride-s", "1",
                    "--draws-per-trajectory", "2", "--out", str(pack)],
                   check=True, capture_output=True)
    return pack


def classify(replay: Path, file: Path, verify: bool) -> str:
    env = dict(os.environ, DVLINIT_FUZZ_VERBOSE="1")
    if not verify:
        env["DVLINIT_FUZZ_PACK_NO_VERIFY"] = "1"
    r = subprocess.run([str(replay), str(file)], env=env, capture_output=True, text=True,
                       errors="replace", timeout=600)
    if r.returncode != 0:
        return "crash"
    errors = [line for line in r.stderr.splitlines() if line.startswith("  error: ")]
    if not errors:
        return "accepted"
    if "digest does not match" in errors[0]:
        return "digest"
    if "sandbox" in errors[0]:
        return "sandbox"
    return "error"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin-dir", type=Path, required=True)
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--pack", type=Path, help="damage this pack instead of a new one")
    ap.add_argument("--json", type=Path, help="write the counts here")
    a = ap.parse_args()
    replay = a.bin_dir / "fuzz_pack_replay"
    kinds = ("digest", "sandbox", "error", "accepted", "crash")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        pack = a.pack or make_pack(a.bin_dir, tmp)
        good = pack.read_bytes()
        has_digest = good.startswith(b"dvlinit-pack-digest\n")
        start = USER_BLOCK if has_digest else 0
        rng = random.Random(a.seed)
        counts = {mode: dict.fromkeys(kinds, 0) for mode in ("verify", "no_verify")}
        for i in range(a.n):
            at = rng.randrange(start, len(good))
            bad = bytearray(good)
            bad[at] ^= rng.randrange(1, 256)
            f = tmp / f"damaged_{i:03d}.h5"
            f.write_bytes(bytes(bad))
            for mode in counts:
                counts[mode][classify(replay, f, mode == "verify")] += 1
    print(f"{a.n} packs of {len(good)} bytes ({'with' if has_digest else 'without'} a digest), "
          f"one byte flipped each (seed {a.seed}):")
    print("| read | " + " | ".join(kinds) + " |")
    print("|---|" + "---|" * len(kinds))
    for mode, c in counts.items():
        print(f"| {mode} | " + " | ".join(str(c[k]) for k in kinds) + " |")
    if a.json:
        a.json.write_text(json.dumps({"n": a.n, "seed": a.seed, "bytes": len(good),
                                      "digest": has_digest, "counts": counts}, indent=1) + "\n")
    return 1 if counts["verify"]["crash"] else 0  # a crash despite the verification


if __name__ == "__main__":
    sys.exit(main())
