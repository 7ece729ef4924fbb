"""docs/OWN_VEHICLE.md, run as written: every ```sh block of the page, in order, in one bash
shell (set -euo pipefail) in an empty folder, with the build's tools on PATH and DVLINIT at the
checkout, on the simulated vehicle of its step 0. Then the check of its step 6: on the held-out
mission, the fine-tuned models are no worse than the shipped ones in `full`'s VRMSE and in its
mean z^2 (as the distance of the terms' mean z^2 from 1, mean |ln mean z^2| over the terms).

    /usr/bin/python3 tests/python/test_walkthrough.py --bin-dir build/bin --source-dir .

Exits 77 (CTest: skipped) without node and Foxglove's libraries (tests/node/node_modules) or
h5py, except under CI=true, where it fails.
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

from harness import fail, need_node

# "No worse": the same seeds and noise for both, so the difference is the networks'; a
# difference below these is no difference (the last digits of a VRMSE, a tenth of a z^2 step).
VRMSE_TOLERANCE = 1e-4  # [m/s]
Z2_TOLERANCE = 0.02      # in mean |ln mean z^2|


def blocks(page):
    text = open(page).read()
    found = re.findall(r"^```sh\n(.*?)^```", text, flags=re.S | re.M)
    if len(found) < 6:
        fail(f"{page}: expected the walkthrough's sh blocks (steps 0-6), found {len(found)}")
    return found


def full_figures(report_dir):
    r = json.load(open(os.path.join(report_dir, "report.json")))
    vrmse = r["average"]["full"]["vrmse_mean"]
    cons = r["consistency"]["methods"]["full"]
    z2 = [x for x in cons["mean_z2"] if x is not None]
    if len(z2) != 9:
        fail(f"{report_dir}: expected the mean z^2 of 9 terms for full, got {cons['mean_z2']}")
    return vrmse, sum(abs(math.log(x)) for x in z2) / len(z2), z2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--keep", help="run in this folder and keep it")
    a = ap.parse_args()
    bin_dir, src = os.path.abspath(a.bin_dir), os.path.abspath(a.source_dir)
    need_node(src)
    page = os.path.join(src, "docs", "OWN_VEHICLE.md")
    script = "set -euo pipefail\n" + "\n".join(blocks(page))
    work = os.path.abspath(a.keep) if a.keep else tempfile.mkdtemp(prefix="dvlinit_walkthrough_")
    os.makedirs(work, exist_ok=True)
    try:
        env = dict(os.environ, DVLINIT=src, PATH=bin_dir + os.pathsep + os.environ["PATH"])
        with open(os.path.join(work, "walkthrough.log"), "w") as log:
            r = subprocess.run(["bash", "-c", script], cwd=work, env=env, stdout=log,
                               stderr=subprocess.STDOUT)
        if r.returncode != 0:
            tail = open(os.path.join(work, "walkthrough.log")).read()[-4000:]
            fail(f"the commands of {page} exited {r.returncode}; the end of their output:\n{tail}")
        pre = full_figures(os.path.join(work, "check_pretrained"))
        ft = full_figures(os.path.join(work, "check_mine_models"))
        print(f"held-out mission 4, full: VRMSE shipped {pre[0]:.5f}, fine-tuned {ft[0]:.5f} m/s")
        print(f"  mean |ln mean z^2|: shipped {pre[1]:.3f}, fine-tuned {ft[1]:.3f}")
        print("  mean z^2 per term (roll, pitch, yaw, k, b), shipped:    " +
              " ".join(f"{x:.2f}" for x in pre[2]))
        print("  mean z^2 per term (roll, pitch, yaw, k, b), fine-tuned: " +
              " ".join(f"{x:.2f}" for x in ft[2]))
        if ft[0] > pre[0] + VRMSE_TOLERANCE:
            fail(f"the fine-tuned models are worse in VRMSE: {ft[0]:.5f} > {pre[0]:.5f} m/s")
        if ft[1] > pre[1] + Z2_TOLERANCE:
            fail(f"the fine-tuned models are worse in mean z^2: {ft[1]:.3f} > {pre[1]:.3f}")
        print("PASS: docs/OWN_VEHICLE.md ran as written; the fine-tuned models are no worse")
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
