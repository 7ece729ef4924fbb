#!/usr/bin/python3
"""--install auto measured (issues 27, 38): the installation terms estimated (the calibration
window's installation posterior; each evaluation log's own terms on that log), against none.

    /usr/bin/python3 scripts/install_auto.py --out docs/results/install_auto

Runs dvl_benchmark --install auto and --install none (the seed's protocol) on
  - public: the public split (calibration 7, evaluation 2, 8, 9, 10; configs/etc_paper.toml);
  - roles: A-KIT trajectories in other roles (calibration 2, evaluation 1, 3, 4, 5, 6, 7), a stand-in
    for recordings we do not have;
  - sim: simulated vehicles (dvl_simulate --all-scenarios with a time offset, a jump of it at 450 s
    and a lever arm; and a quiet straight run without attitude oscillation or current, whose terms
    it cannot determine), calibration on the straight run, evaluation on all six;
and writes each report (<out>/<family>_auto/, <out>/<family>_none/) and summary.json: per family the
average VRMSE of each row with and without the installation, and per evaluation log where a term
fell back (not determined, conflicting or refused) the VRMSE of full with the installation over
full without (target: at most 1.01).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ROWS = "baseline,full,oracle"


def run_one(a, name, data, calib, evals, mode, extra):
    out = os.path.join(a.out, f"{name}_{mode}")
    cmd = [os.path.join(a.bin_dir, "dvl_benchmark"), "--data", data, "--calib", calib, "--eval", evals,
           "--install", mode, "--methods", ROWS, "--out", out, "--quiet", "--repeats", str(a.repeats), *extra]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    return json.load(open(os.path.join(out, "report.json"))), " ".join(cmd[1:])


def benchmark(a, name, data, calib, evals, extra=()):
    """The family with and without the installation: ({"auto": report, "none": report}, commands)."""
    reps, cmds = {}, []
    for mode in ("auto", "none"):
        reps[mode], cmd = run_one(a, name, data, calib, evals, mode, extra)
        cmds.append(cmd)
    return reps, cmds


def summarise(reps):
    avg = {f"{m} ({mode})": reps[mode]["average"][m]["vrmse_mean"] for mode in ("auto", "none")
           for m in reps[mode]["average"]}
    fallback = []
    for etc, plain in zip(reps["auto"]["etcs"], reps["none"]["etcs"]):
        ms = etc["methods"]
        for log, inst in ms["full"]["install"]["logs"].items():
            src = inst["source"]
            fell = [s for s in src["dt"] + src["lever_arm"] if s != "log"]
            if fell:
                fi, f = ms["full"]["per_trajectory"][log], plain["methods"]["full"]["per_trajectory"][log]
                fallback.append({"etc": etc["name"], "log": int(log), "sources": src, "full (none)": f,
                                 "full (auto)": fi, "ratio": fi / f})
    return {"average": avg, "fallback_logs": fallback,
            "fallback_worst_ratio": max((x["ratio"] for x in fallback), default=None)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--data", default=os.environ.get("DVLINIT_AKIT_DIR", "../shared/data/akit"))
    ap.add_argument("--out", required=True)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--families", default="public,roles,sim")
    a = ap.parse_args()
    fams = a.families.split(",")
    res = {"meta": {"command": "scripts/install_auto.py " + " ".join(sys.argv[1:]), "rows": ROWS}}
    if "public" in fams:
        rep, cmd = benchmark(a, "public", a.data, "7", "2,8,9,10")
        res["public"] = {"command": cmd, **summarise(rep)}
    if "roles" in fams:
        rep, cmd = benchmark(a, "roles", a.data, "2", "1,3,4,5,6,7")
        res["roles"] = {"command": cmd, **summarise(rep)}
    if "sim" in fams:
        with tempfile.TemporaryDirectory() as work:
            sim = os.path.join(work, "sim")
            sim_cmd = [os.path.join(a.bin_dir, "dvl_simulate"), "--all-scenarios", "--seed", "31", "--duration-s", "900",
                       "--dvl-time-offset-s", "0.6", "--dvl-time-offset-jump-s", "0.8", "--dvl-time-offset-jump-at-s",
                       "450", "--lever-arm-m=-1.2,0.15,0.4", "--attitude-osc-deg", "3", "--dvl-noise-std", "0.01",
                       "--out", sim]
            subprocess.run(sim_cmd, check=True, capture_output=True)
            # Trajectory 6: a straight run without attitude oscillation or current, whose terms the
            # log cannot determine (the fallback).
            quiet = os.path.join(work, "quiet")
            quiet_cmd = [os.path.join(a.bin_dir, "dvl_simulate"), "--scenario", "straight", "--seed", "36",
                         "--duration-s", "900", "--attitude-osc-deg", "0", "--current-mps", "0",
                         "--dvl-time-offset-s", "0.6", "--lever-arm-m=-1.2,0.15,0.4", "--dvl-noise-std", "0.01",
                         "--out", quiet]
            subprocess.run(quiet_cmd, check=True, capture_output=True)
            os.makedirs(os.path.join(sim, "Trajectory6"))
            for f in os.listdir(os.path.join(quiet, "Trajectory1")):
                os.replace(os.path.join(quiet, "Trajectory1", f),
                           os.path.join(sim, "Trajectory6", f.replace("trajectory1", "trajectory6")))
            rep, cmd = benchmark(a, "sim", sim, "1", "1,2,3,4,5,6", ["--sensor", "simulated"])
            res["sim"] = {"command": [c.replace(work, "WORK") for c in cmd],
                          "simulated_with": [" ".join(sim_cmd[1:]).replace(work, "WORK"),
                                             " ".join(quiet_cmd[1:]).replace(work, "WORK") +
                                             " (its Trajectory1 as WORK/sim/Trajectory6)"],
                          **summarise(rep)}
    for name in ("public", "roles", "sim"):
        if name in res:
            r = res[name]
            print(f"{name}: " + ", ".join(f"{m} {v:.4f}" for m, v in r["average"].items()) +
                  f"; fallback logs {len(r['fallback_logs'])}, worst full (auto) / full (none) "
                  f"{r['fallback_worst_ratio']}")
    tmp = os.path.join(a.out, "summary.json.tmp")
    with open(tmp, "w") as f:
        json.dump(res, f, indent=1)
        f.write("\n")
    os.replace(tmp, os.path.join(a.out, "summary.json"))


if __name__ == "__main__":
    main()
