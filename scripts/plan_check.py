#!/usr/bin/python3
"""dvl_plan's advice checked against what happens (issue 40, item 3). 20 simulated vehicles with a
world current, each drawn here (seeded), fly 100 s straight and then each of three manoeuvres:
a 90 deg turn (dvl_simulate's square, its first leg 100 s), a 180 deg turn (the lawnmower) and
60 s more straight on (straight). For each: dvl_plan on the first 100 s predicts every term's
sigma after the manoeuvre and when each target is met; dvl_watch on the same log (a report every
second from 100 s) gives the sigma the installation posterior achieves (sigma (a)). Reports per
term the predicted over the achieved sigma at the manoeuvre's end (median and worst |ratio - 1|),
and the predicted over the achieved time to target where both meet it within the manoeuvre.
The current along the track is given to dvl_plan from the simulation (--current-along-mps: a
straight window cannot tell it from the speed); with --no-current-along it is left at 0.

  /usr/bin/python3 scripts/plan_check.py --bin-dir build/bin --out docs/results/plan/plan_check.json
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from write_json import write_json  # noqa: E402

TERMS = ["roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z", "dt", "l_x", "l_y", "l_z"]
MANOEUVRES = [("turn:90", "square"), ("turn:180", "lawnmower"), ("straight:60", "straight")]
TARGETS = "yaw=0.1,pitch=0.1,roll=0.5,k_x=0.1,k_y=0.5,dt=0.05,l_x=0.05,l_y=0.05"
BASE_S = 100.0


def run(cmd, cwd):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"plan_check: {' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    return r


def vehicle(rng, v):
    return {"speed": rng.uniform(1.2, 2.5), "current": rng.uniform(0.1, 0.5),
            "current_dir": rng.uniform(0, 360), "noise": rng.uniform(0.003, 0.01),
            "misalign": rng.uniform(-2, 2, 3), "lever": rng.uniform(-1, 1, 3),
            "dt": rng.uniform(-0.5, 0.5), "turn_rate": rng.uniform(2, 5), "seed": 100 + v}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin-dir", default="build/bin")
    ap.add_argument("--out", required=True)
    ap.add_argument("--vehicles", type=int, default=20)
    ap.add_argument("--seed", type=int, default=40)
    ap.add_argument("--no-current-along", action="store_true")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    tool = lambda name: os.path.join(os.path.abspath(a.bin_dir), name)  # noqa: E731
    cases = []
    with tempfile.TemporaryDirectory(prefix="dvlinit_plan_check_") as work:
        for v in range(a.vehicles):
            p = vehicle(rng, v)
            for manoeuvre, scenario in MANOEUVRES:
                name = f"v{v}_{scenario}"
                # The manoeuvre's length as dvl_plan lays it out (turn: angle / rate + the 5 s ramp).
                amount = float(manoeuvre.split(":")[1])
                dur = amount if scenario == "straight" else amount / p["turn_rate"] + 5.0
                run([tool("dvl_simulate"), "--scenario", scenario, "--leg-s", str(BASE_S),
                     "--duration-s", str(BASE_S + dur + 5), "--speed-mps", "%.4f" % p["speed"],
                     "--turn-rate-dps", "%.4f" % p["turn_rate"], "--world-current-mps", "%.4f" % p["current"],
                     "--world-current-dir-deg", "%.3f" % p["current_dir"], "--dvl-noise-std", "%.5f" % p["noise"],
                     "--dvl-misalign-deg", ",".join("%.4f" % x for x in p["misalign"]),
                     "--lever-arm-m", ",".join("%.4f" % x for x in p["lever"]),
                     "--dvl-time-offset-s", "%.4f" % p["dt"], "--seed", str(p["seed"]), "--out", name], work)
                folder = os.path.join(work, name, "Trajectory1")
                gt = np.loadtxt(os.path.join(folder, "GT_trajectory1.csv"), delimiter=",", skiprows=1)
                yaw = gt[int(round(BASE_S)), 9]
                along = 0.0 if a.no_current_along else p["current"] * math.cos(math.radians(p["current_dir"]) - yaw)
                common = ["--calib", folder, "--method", "physics", "--sensor", "simulated", "--threads", "1",
                          "--targets", TARGETS]
                run([tool("dvl_plan"), *common, "--calib-window-s", str(BASE_S), "--manoeuvres", manoeuvre,
                     "--turn-rate-dps", "%.4f" % p["turn_rate"], "--current-along-mps", "%.5f" % along,
                     "--out", os.path.join(work, name + "_plan")], work)
                plan = json.load(open(os.path.join(work, name + "_plan", "plan.json")))
                pred = plan["ranking"][0]
                run([tool("dvl_watch"), *common, "--first-s", str(BASE_S), "--every-s", "1",
                     "--max-s", "%.3f" % (BASE_S + pred["duration_s"]), "--out", os.path.join(work, name + "_watch")],
                    work)
                watch = json.load(open(os.path.join(work, name + "_watch", "watch.json")))
                end = watch["reports"][-1]
                case = {"vehicle": v, "manoeuvre": manoeuvre, "duration_s": pred["duration_s"],
                        "achieved_at_s": end["t_s"] - BASE_S, "ratio": {}, "time_ratio": {}}
                for t in TERMS:
                    ps, acs = pred["sigma_after"][t], end["terms"][t]["sigma"]
                    if ps is not None and acs:
                        case["ratio"][t] = ps / acs
                for tgt in watch["targets"]:
                    term = tgt["term"]
                    pt, at = pred["target_met_s"].get(term), tgt["reached_at_s"]
                    if pt is not None and at is not None and pt > 0 and at - BASE_S > 0:
                        case["time_ratio"][term] = pt / (at - BASE_S)
                cases.append(case)
                print(f"vehicle {v:2d} {manoeuvre:11s}: predicted/achieved sigma "
                      + " ".join(f"{t} {case['ratio'][t]:.2f}" for t in ("roll", "pitch", "yaw", "k_x", "dt", "l_y")
                                 if t in case["ratio"]))
    summary = {}
    for t in TERMS:
        r = np.array([c["ratio"][t] for c in cases if t in c["ratio"]])
        if len(r):
            dev = np.abs(r - 1)
            summary[t] = {"cases": int(len(r)), "median_ratio": float(np.median(r)),
                          "median_abs_dev": float(np.median(dev)), "worst_abs_dev": float(dev.max())}
    times = np.array([x for c in cases for x in c["time_ratio"].values()])
    result = {"meta": {"command": "/usr/bin/python3 scripts/plan_check.py --bin-dir build/bin --out " + a.out
                                  + (" --no-current-along" if a.no_current_along else ""),
                       "vehicles": a.vehicles, "seed": a.seed, "manoeuvres": [m for m, _ in MANOEUVRES],
                       "targets": TARGETS, "method": "physics", "sigma": "a (this log)",
                       "current_along": "none (0)" if a.no_current_along else "from the simulation"},
              "per_term": summary,
              "time_to_target": {"cases": int(len(times)),
                                 "median_abs_dev": float(np.median(np.abs(times - 1))) if len(times) else None,
                                 "median_ratio": float(np.median(times)) if len(times) else None},
              "cases": cases}
    write_json(a.out, result)
    for t, s in summary.items():
        print(f"{t:5s}: median predicted/achieved {s['median_ratio']:.2f}, median |ratio - 1| "
              f"{s['median_abs_dev']:.2f}, worst {s['worst_abs_dev']:.2f} ({s['cases']} cases)")
    print("time to target: median |ratio - 1| %s over %d cases" % (result["time_to_target"]["median_abs_dev"], len(times)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
