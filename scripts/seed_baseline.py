#!/usr/bin/python3
"""Does the authors' baseline (Wahba's SVD without the determinant guard) explain why our public
baseline is 0.2133 m/s where the seed paper reports 0.5768? (issue 28, item 1)

    /usr/bin/python3 scripts/seed_baseline.py --out docs/results/seed/seed_baseline.json

For every A-KIT trajectory as the calibration log (its first 25 s window, ETC1-ETC5 of
configs/etc_paper.toml, 5 repeats) and the public evaluation trajectories 2, 8, 9, 10 (those
but the calibration one), dvl_benchmark runs the rows baseline and seed_baseline; counted: the
windows whose unguarded SVD is a reflection (det U V^T < 0), and the VRMSE of both rows.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--data", default=os.environ.get("DVLINIT_AKIT_DIR", "../shared/data/akit"))
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for calib in range(1, 11):
            evals = ",".join(str(e) for e in (2, 8, 9, 10) if e != calib)
            out = os.path.join(work, f"c{calib}")
            subprocess.run([os.path.join(a.bin_dir, "dvl_benchmark"), "--data", a.data, "--calib", str(calib),
                            "--eval", evals, "--methods", "baseline,seed_baseline", "--out", out, "--quiet"],
                           check=True, capture_output=True)
            rep = json.load(open(os.path.join(out, "report.json")))
            windows = reflections = 0
            for etc in rep["etcs"]:
                for e in etc["methods"]["seed_baseline"]["estimates"]:
                    windows += 1
                    reflections += bool(e.get("reflection"))
            rows.append({"calibration": calib, "evaluation": evals, "windows": windows, "reflections": reflections,
                         "baseline": rep["average"]["baseline"]["vrmse_mean"],
                         "seed_baseline": rep["average"]["seed_baseline"]["vrmse_mean"]})
            r = rows[-1]
            print(f"calib {calib}: {reflections}/{windows} reflections; baseline {r['baseline']:.4f}, "
                  f"seed_baseline {r['seed_baseline']:.4f}")
    res = {"meta": {"command": "scripts/seed_baseline.py " + " ".join(sys.argv[1:]),
                    "paper_baseline_average": 0.5768},
           "rows": rows,
           "reflections": sum(r["reflections"] for r in rows), "windows": sum(r["windows"] for r in rows),
           "max_abs_vrmse_difference": max(abs(r["seed_baseline"] - r["baseline"]) for r in rows)}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out + ".tmp", "w") as f:
        json.dump(res, f, indent=1)
        f.write("\n")
    os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
