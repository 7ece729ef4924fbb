#!/usr/bin/python3
"""Are the installation terms' sigmas right? (issue 27, item 4)  Simulated logs with the time
offset and the lever arm drawn at random (seeded), each estimated by dvl_calibrate_install on its
own log; per term the mean z and mean z^2 of z = (estimate - truth) / sigma over the draws (right
sigmas: 0 and 1; the target is mean z^2 in [0.5, 2]).

    /usr/bin/python3 scripts/install_consistency.py --draws 40 --seed 7 \
        --out docs/results/install/consistency.json
    /usr/bin/python3 scripts/install_consistency.py --per-log --jumps 0.5 --draws 40 --seed 7 \
        --out docs/results/install/consistency_auto.json

--per-log estimates each log as --install auto does (dvl_calibrate_install --per-log: changes of
the time offset found, an offset per segment); --jumps F gives that fraction of the draws a jump
of the offset (800 s logs, the jump at 250-550 s, of 0.3-1.0 s either way, drawn from a generator
of its own so that the other draws are those without --jumps). Each segment's offset is judged
against the truth's mean over it (what one offset there fits); jumps found, missed and found where there is none are counted.

Each draw: dvl_simulate (a scenario drawn from lawnmower, square, long_turn and dive_and_turn,
400 s at 1 Hz, dt uniform in [-1, 1] s, lever arm uniform in [-1, 1] m per axis, white DVL noise
of 0.005-0.02 m/s and a slow DVL error of 0-0.005 m/s), then dvl_calibrate_install on it. The
draws and the tools' seeds come from --seed.
"""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TERMS = ["dt", "lever_x", "lever_y", "lever_z"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--out", help="results file (JSON, written atomically)")
    ap.add_argument("--per-log", action="store_true", help="estimate as --install auto does")
    ap.add_argument("--jumps", type=float, default=0.0, help="fraction of draws with a jump")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    z = {t: [] for t in TERMS}
    records = []
    counts = {"jumps_drawn": 0, "jumps_found": 0, "jumps_missed": 0, "false_jumps": 0,
              "jump_time_errors_s": []}
    with tempfile.TemporaryDirectory() as work:
        for d in range(a.draws):
            truth = {"dt": rng.uniform(-1, 1), "lever": [rng.uniform(-1, 1) for _ in range(3)]}
            scenario = rng.choice(["lawnmower", "square", "long_turn", "dive_and_turn"])
            noise, slow = rng.uniform(0.005, 0.02), rng.uniform(0.0, 0.005)
            jr = random.Random(a.seed * 7919 + d)
            jump = None
            if jr.random() < a.jumps:
                jump = {"at_s": jr.uniform(250, 550),
                        "dt_s": jr.choice([-1, 1]) * jr.uniform(0.3, 1.0)}
            sim = os.path.join(work, f"sim{d}")
            extra = ["--dvl-time-offset-jump-s", repr(jump["dt_s"]),
                     "--dvl-time-offset-jump-at-s", repr(jump["at_s"])] if jump else []
            subprocess.run([os.path.join(a.bin_dir, "dvl_simulate"), "--scenario", scenario,
                            "--duration-s", "800" if jump else "400", "--seed", str(a.seed * 1000 + d),
                            *extra,
                            "--dvl-time-offset-s", repr(truth["dt"]),
                            "--lever-arm-m", ",".join(repr(x) for x in truth["lever"]),
                            "--dvl-noise-std", repr(noise), "--dvl-slow-std", repr(slow),
                            "--out", sim], check=True, capture_output=True)
            out = os.path.join(work, f"install{d}.json")
            r = subprocess.run([os.path.join(a.bin_dir, "dvl_calibrate_install"), "--data", sim,
                                "--trajectories", "1", "--out", out]
                               + (["--per-log", "--sensor", "simulated"] if a.per_log else []),
                               capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"draw {d}: dvl_calibrate_install failed: {r.stderr[-800:]}")
            est = json.load(open(out))
            if a.per_log:
                est = est["logs"][0]["estimate"]
            # Segments: (start, offset, sigma); the truth at each one's middle.
            found = est.get("jumps", [])
            starts = [0.0] + [j["at_s"] for j in found]
            ends = starts[1:] + [800.0 if jump else 400.0]
            segs = [(est["dt_s"], est["dt_sigma_s"])] + [(j["dt_s"], j["dt_sigma_s"]) for j in found]
            def true_dt(s0, s1):  # the truth's mean over [s0, s1): what one offset there fits
                after = max(0.0, s1 - max(s0, jump["at_s"])) if jump else 0.0
                return truth["dt"] + (jump["dt_s"] * after / (s1 - s0) if jump else 0.0)
            seg_z = [(dt - true_dt(s0, s1)) / sd for (dt, sd), s0, s1 in zip(segs, starts, ends)]
            counts["jumps_drawn"] += 1 if jump else 0
            if jump and found:
                counts["jumps_found"] += 1
                counts["jump_time_errors_s"].append(min(abs(j["at_s"] - jump["at_s"]) for j in found))
                counts["false_jumps"] += len(found) - 1
            elif jump:
                counts["jumps_missed"] += 1
            else:
                counts["false_jumps"] += len(found)
            zs = {"dt": seg_z[0]}
            for k, zk in enumerate(seg_z[1:]):
                z["dt"].append(zk)  # later segments: one more dt each
            for i, t in enumerate(TERMS[1:]):
                zs[t] = (est["lever_arm_m"][i] - truth["lever"][i]) / est["lever_arm_sigma_m"][i]
            for t in TERMS:
                z[t].append(zs[t])
            records.append({"draw": d, "scenario": scenario, "dvl_noise_std": noise, "dvl_slow_std": slow,
                            "truth": truth, "jump": jump, "segment_z": seg_z,
                            "estimate": {"dt_s": est["dt_s"], "dt_sigma_s": est["dt_sigma_s"],
                                         "jumps": found,
                                                         "lever_arm_m": est["lever_arm_m"],
                                                         "lever_arm_sigma_m": est["lever_arm_sigma_m"]},
                            "z": zs})
    summary = {t: {"mean_z": sum(v) / len(v), "mean_z2": sum(x * x for x in v) / len(v),
                   "within_2sigma": sum(abs(x) <= 2 for x in v) / len(v)} for t, v in z.items()}
    res = {"meta": {"command": "scripts/install_consistency.py " + " ".join(sys.argv[1:]),
                    "draws": a.draws, "seed": a.seed, "target_mean_z2": [0.5, 2.0],
                    "per_log": a.per_log, "jump_fraction": a.jumps},
           "summary": summary, "jumps": counts, "records": records}
    print("term      mean z   mean z^2   within 2 sigma")
    for t, s in summary.items():
        print(f"{t:8s} {s['mean_z']:+7.2f}   {s['mean_z2']:7.2f}   {s['within_2sigma']:.2f}")
    print("jumps: drawn {jumps_drawn}, found {jumps_found}, missed {jumps_missed}, false {false_jumps}; "
          "time errors {jump_time_errors_s}".format(**counts))
    if a.out:
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        tmp = a.out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(res, f, indent=1)
            f.write("\n")
        os.replace(tmp, a.out)


if __name__ == "__main__":
    main()
