#!/usr/bin/python3
"""full against the baseline on a fleet of simulated vehicles no training run used.

Each vehicle's settings are drawn from the ranges below by a seeded generator (seed, then the
vehicle's index), written by `dvl_simulate --all-scenarios`, and run through `dvl_benchmark`
(calibration 1, evaluation 2-5, rows baseline, physics, full, oracle) with each ETC table. One vehicle is
a noisy comparison (on most of them every method sits near the oracle's floor); the fleet says
how often and by how much full beats the baseline.

  /usr/bin/python3 scripts/fleet_vs_baseline.py --bin-dir build/bin --n 20 --seed 2026 \
      --out runs/fleet --json docs/results/reliability/fleet_vs_baseline.json
--require-full-better (the CTest fleet_full_vs_baseline): exit 1 unless, for every table, full's
VRMSE averaged over the fleet is lower than the baseline's.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from write_json import write_json  # noqa: E402

# Uniform ranges of the vehicles' settings (dvl_simulate's flags), fixed before any run.
RANGES = {
    "speed_mps": (1.0, 2.6),
    "current_fraction": (0.0, 0.3),  # --current-mps = fraction * speed
    "dvl_noise_std": (0.001, 0.008),
    "dvl_time_offset_s": (0.0, 0.4),
    "lever_arm_m": (-0.8, 0.8),  # each axis
    "attitude_osc_deg": (0.0, 2.0),
}


def draw(seed, index):
    rng = np.random.default_rng([seed, index])
    u = lambda k: float(rng.uniform(*RANGES[k]))  # noqa: E731
    speed = u("speed_mps")
    return {
        "seed": int(seed * 1000 + index),
        "speed_mps": round(speed, 3),
        "current_mps": round(u("current_fraction") * speed, 3),
        "dvl_noise_std": round(u("dvl_noise_std"), 4),
        "dvl_time_offset_s": round(u("dvl_time_offset_s"), 3),
        "lever_arm_m": [round(float(rng.uniform(*RANGES["lever_arm_m"])), 2) for _ in range(3)],
        "attitude_osc_deg": round(u("attitude_osc_deg"), 2),
    }


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"fleet_vs_baseline: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--n", type=int, default=20, help="number of vehicles")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--tables", default="paper,check", help="ETC tables of configs/etc_<name>.toml")
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--out", help="folder kept for the data and reports (default: a temporary one)")
    ap.add_argument("--json", help="result file")
    ap.add_argument("--require-full-better", action="store_true",
                    help="exit 1 unless full's fleet mean VRMSE is below the baseline's per table")
    a = ap.parse_args()
    tables = a.tables.split(",")
    tmp = None if a.out else tempfile.TemporaryDirectory()
    out = a.out or tmp.name
    os.makedirs(out, exist_ok=True)
    vehicles = []
    for i in range(a.n):
        v = draw(a.seed, i)
        data = os.path.join(out, f"vehicle_{i}")
        if not os.path.isdir(data):
            run([os.path.join(a.bin_dir, "dvl_simulate"), "--all-scenarios", "--seed", str(v["seed"]),
                 "--speed-mps", str(v["speed_mps"]), "--current-mps", str(v["current_mps"]),
                 "--dvl-noise-std", str(v["dvl_noise_std"]),
                 "--dvl-time-offset-s", str(v["dvl_time_offset_s"]),
                 "--lever-arm-m=" + ",".join(str(x) for x in v["lever_arm_m"]),
                 "--attitude-osc-deg", str(v["attitude_osc_deg"]), "--out", data])
        v["tables"] = {}
        for t in tables:
            rep = os.path.join(out, f"vehicle_{i}_{t}")
            run([os.path.join(a.bin_dir, "dvl_benchmark"), "--data", data, "--calib", "1",
                 "--eval", "2,3,4,5", "--methods", "baseline,physics,full,oracle",
                 "--etcs", os.path.join(HERE, "..", "configs", f"etc_{t}.toml"),
                 "--threads", str(a.threads), "--quiet", "--out", rep])
            with open(os.path.join(rep, "report.json")) as f:
                avg = json.load(f)["average"]
            v["tables"][t] = {m: {"vrmse_mean": avg[m]["vrmse_mean"],
                                  "align_err_deg": avg[m]["align_err_deg"]}
                              for m in ("baseline", "physics", "full", "oracle")}
        vehicles.append(v)
        r = {t: round(x["full"]["vrmse_mean"] / x["baseline"]["vrmse_mean"], 3)
             for t, x in v["tables"].items()}
        print(f"vehicle {i}: full / baseline {r}", file=sys.stderr)
    summary = {}
    for t in tables:
        full, base, orac, phys = (np.array([v["tables"][t][m]["vrmse_mean"] for v in vehicles])
                                  for m in ("full", "baseline", "oracle", "physics"))
        ratio = full / base
        summary[t] = {
            "vehicles": len(vehicles),
            "full_wins": int((full < base).sum()),
            "full_mean": float(full.mean()), "baseline_mean": float(base.mean()),
            "oracle_mean": float(orac.mean()), "physics_mean": float(phys.mean()),
            "full_wins_over_physics": int((full < phys).sum()),
            "improvement_pct": float(100 * (1 - full.mean() / base.mean())),
            "ratio_median": float(np.median(ratio)),
            "ratio_min": float(ratio.min()), "ratio_max": float(ratio.max()),
        }
    result = {"command": " ".join(sys.argv), "seed": a.seed, "ranges": RANGES,
              "summary": summary, "vehicles": vehicles}
    print(json.dumps(summary, indent=2))
    if a.json:
        write_json(a.json, result)
    worse = [f"{t}: full {x['full_mean']:.5f} m/s, baseline {x['baseline_mean']:.5f} m/s"
             for t, x in summary.items() if not x["full_mean"] < x["baseline_mean"]]
    if a.require_full_better and worse:
        sys.exit("fleet_vs_baseline: full's VRMSE averaged over the fleet is not below the "
                 "baseline's: " + "; ".join(worse))


if __name__ == "__main__":
    main()
