"""Every data tool on one recording in five forms gives one result: an A-KIT folder written by
dvl_simulate (a lawnmower with a lever arm, a DVL time offset and DVL noise), the same recording
as a plain CSV log, a ROS 1 bag (Python's rosbag, tests/python/make_bags.py), an MCAP and a
rosbag2 Jazzy db3 (Foxglove's writer and CDR, tests/node/recording.mjs). Each ROS log holds the
DVL twist and the odometry in REP-103 axes at the folder's stamps, so the tools read the same
samples; the target (issue 26) is the CSV's result within 0.5 deg and 1e-3 m/s.

    /usr/bin/python3 tests/python/test_same_recording.py --bin-dir build/bin --source-dir .

dvl_infer, dvl_benchmark, dvl_align_eval, dvl_noise, dvl_pack and dvl_priors run on the CSV and on
each ROS log; dvl_calibrate_install (which needs a body rate, which a plain CSV has not) on the folder and
on each ROS log. A log the tools take is numbered 2001 as a trajectory (the first log a tool
names), so its noise is the same in every form. Exits 77 (CTest: skipped) where rosbag or
Foxglove's libraries are missing, except under CI=true, where it fails.
"""
import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import tomllib

import numpy as np

from harness import fail, need_modules, need_node, run

FORMS = ("bag", "mcap", "db3")


def rot(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def write_csv_log(folder, out):
    """The plain CSV log of TrajectoryN: the DVL (its frame) and the GT body velocity (FRD)."""
    dvl = np.loadtxt(os.path.join(folder, "DVL_trajectory1.csv"), delimiter=",", skiprows=1)
    gt = np.loadtxt(os.path.join(folder, "GT_trajectory1.csv"), delimiter=",", skiprows=1)
    with open(out, "w") as f:
        f.write("time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z\n")
        for d, g in zip(dvl, gt):
            v_b = rot(g[7], g[8], g[9]).T @ g[4:7]
            f.write(",".join(repr(float(x)) for x in [d[0], *d[1:4], *v_b]) + "\n")


def close(name, a, b, tol):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        fail(f"{name}: shapes {a.shape} and {b.shape}")
    d = float(np.max(np.abs(a - b))) if a.size else 0.0
    print(f"  {name}: largest difference {d:.3g} (tolerance {tol:g})")
    if not d <= tol:
        fail(f"{name}: {a} against {b}: differ by {d:.3g} > {tol:g}")


def benchmark(bin_dir, work, spec, tag):
    # --install none: the CSV carries no body rate, so --install auto (the default) would
    # estimate the lever arm on the ROS logs and not on it; the readers are compared like for like.
    out = os.path.join(work, "bm_" + tag)
    run([os.path.join(bin_dir, "dvl_benchmark"), "--calib", spec, "--eval", spec, "--methods",
         "baseline,physics,full", "--repeats", "2", "--sensor", "simulated", "--threads", "1",
         "--install", "none", "--quiet", "--out", out], work)
    avg = json.load(open(os.path.join(out, "report.json")))["average"]
    return {m: (v["vrmse_mean"], v.get("align_err_deg", 0.0)) for m, v in avg.items()}


def align_eval(bin_dir, work, spec, tag):
    out = os.path.join(work, "ae_" + tag)
    run([os.path.join(bin_dir, "dvl_align_eval"), "--calib", spec, "--eval", spec, "--repeats", "1",
         "--sensor", "simulated", "--threads", "1", "--out", out], work)
    return json.load(open(os.path.join(out, "align_eval.json")))


def noised(bin_dir, src, work, spec, tag):
    out = os.path.join(work, "noise_" + tag)
    run([os.path.join(bin_dir, "dvl_noise"), "--trajectories", spec, "--etcs",
         os.path.join(src, "configs", "etc_paper.toml"), "--etc", "ETC2", "--out", out], work)
    folder = os.path.join(out, "Trajectory2001")
    return (np.loadtxt(os.path.join(folder, "DVL_trajectory2001.csv"), delimiter=",", skiprows=1),
            np.loadtxt(os.path.join(folder, "REF_trajectory2001.csv"), delimiter=",", skiprows=1))


def packed(bin_dir, work, spec, tag):
    import h5py
    out = os.path.join(work, tag + ".h5")
    run([os.path.join(bin_dir, "dvl_pack"), "--trajectories", spec, "--draws-per-trajectory", "2",
         "--window-s", "25", "--stride-s", "20", "--out", out], work)
    with h5py.File(out, "r") as f:
        return f["inputs"][...], f["meta/trajectory"][...]


def priors(bin_dir, work, spec, tag):
    out = os.path.join(work, "prior_" + tag + ".toml")
    run([os.path.join(bin_dir, "dvl_priors"), "--trajectories", spec, "--sensor", "simulated",
         "--out", out], work)
    return tomllib.load(open(out, "rb"))


def infer(bin_dir, work, spec, tag):
    out = os.path.join(work, "infer_" + tag)
    run([os.path.join(bin_dir, "dvl_infer"), "--calib", spec, "--sensor", "simulated", "--threads",
         "1", "--calib-start-s", "100", "--install", "none", "--out", out], work)  # as benchmark()
    return json.load(open(os.path.join(out, "estimate.json")))


def install(bin_dir, work, spec, tag, expect_ok=True):
    out = os.path.join(work, "install_" + tag + ".json")
    r = run([os.path.join(bin_dir, "dvl_calibrate_install"), "--trajectories", spec, "--out", out],
            work, expect_ok)
    return json.load(open(out)) if expect_ok else r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--source-dir", required=True)
    a = ap.parse_args()
    bin_dir, src = os.path.abspath(a.bin_dir), os.path.abspath(a.source_dir)
    node_dir = need_node(src)
    need_modules("rosbag", "h5py")
    work = tempfile.mkdtemp(prefix="dvlinit_same_recording_")
    try:
        run([os.path.join(bin_dir, "dvl_simulate"), "--scenario", "lawnmower", "--duration-s", "400",
             "--lever-arm-m", "0.6,0.1,0.3", "--dvl-time-offset-s", "0.4", "--dvl-noise-std", "0.005",
             "--seed", "5", "--out", "sim"], work)
        folder = os.path.join(work, "sim", "Trajectory1")
        specs = {"csv": "recording.csv", "bag": "recording.bag", "mcap": "recording.mcap",
                 "db3": os.path.join("db3", "seed_jazzy.db3")}
        write_csv_log(folder, os.path.join(work, specs["csv"]))
        run(["/usr/bin/python3", os.path.join(src, "tests", "python", "make_bags.py"), "sim", "1",
             specs["bag"], "--jitter-s", "0", "--ref-rate-hz", "1"], work)
        run(["node", os.path.join(node_dir, "recording.mjs"), "sim", "1", specs["mcap"], "db3"], work)

        results = {}
        for tag, spec in specs.items():
            results[tag] = {"benchmark": benchmark(bin_dir, work, spec, tag),
                            "align_eval": align_eval(bin_dir, work, spec, tag),
                            "noise": noised(bin_dir, src, work, spec, tag),
                            "pack": packed(bin_dir, work, spec, tag),
                            "priors": priors(bin_dir, work, spec, tag),
                            "infer": infer(bin_dir, work, spec, tag)}
        inst_folder = install(bin_dir, work, folder, "folder")
        refused = install(bin_dir, work, specs["csv"], "csv", expect_ok=False)
        if refused.returncode == 0 or "body rate" not in refused.stderr:
            fail("dvl_calibrate_install on a CSV without a body rate: expected a refusal naming "
                 "the body rate, got exit %d: %s" % (refused.returncode, refused.stderr[-500:]))
        base = results["csv"]
        for tag in FORMS:
            print(f"{tag} against the CSV:")
            r = results[tag]
            for m, (vrmse, err) in base["benchmark"].items():
                close(f"dvl_benchmark {m} VRMSE [m/s]", r["benchmark"][m][0], vrmse, 1e-3)
                close(f"dvl_benchmark {m} alignment error [deg]", r["benchmark"][m][1], err, 0.5)
            for s in ("calibration window", "evaluation windows"):
                for m in base["align_eval"][s]:
                    keys = ("mae_roll_deg", "mae_pitch_deg", "mae_yaw_deg", "geodesic_deg")
                    close(f"dvl_align_eval {s} {m} errors [deg]",
                          [r["align_eval"][s][m][k] for k in keys],
                          [base["align_eval"][s][m][k] for k in keys], 0.5)
            close("dvl_noise DVL [m/s]", r["noise"][0][:, 1:], base["noise"][0][:, 1:], 1e-3)
            close("dvl_noise reference [m/s]", r["noise"][1][:, 1:], base["noise"][1][:, 1:], 1e-3)
            close("dvl_pack inputs [m/s]", r["pack"][0], base["pack"][0], 1e-3)
            if not (r["pack"][1] == base["pack"][1]).all():
                fail("dvl_pack: /meta/trajectory differs")
            for key in ("rotation_mean_deg", "rotation_sd_deg"):
                close(f"dvl_priors {key}", r["priors"]["systematic"][key],
                      base["priors"]["systematic"][key], 0.5)
            for key in ("scale_mean_pct", "scale_sd_pct"):
                close(f"dvl_priors {key} [%]", r["priors"]["systematic"][key],
                      base["priors"]["systematic"][key], 0.1)
            # A ROS log's estimate is given in its body frame (REP-103 FLU), and in FRD beside it.
            if r["infer"]["body_frame"] != "flu" or base["infer"]["body_frame"] != "frd":
                fail("dvl_infer: expected the bag's estimate in FLU and the CSV's in FRD")
            for key, tol in (("euler_deg", 0.5), ("k", 1e-3), ("b", 1e-3)):
                close(f"dvl_infer {key} (FRD)", r["infer"]["internal_frd"][key], base["infer"][key], tol)
            close("dvl_infer euler_sigma_deg", r["infer"]["euler_sigma_deg"],
                  base["infer"]["euler_sigma_deg"], 0.5)
            inst = install(bin_dir, work, specs[tag], tag)
            print(f"{tag} against the folder (dvl_calibrate_install):")
            close("install dt [s]", inst["dt_s"], inst_folder["dt_s"], 0.05)
            close("install lever arm [m]", inst["lever_arm_m"], inst_folder["lever_arm_m"], 0.05)
            close("install residual [m/s]", inst["residual_rms_mps"], inst_folder["residual_rms_mps"], 1e-3)
        print(f"true dt 0.4 s, lever arm [0.6, 0.1, 0.3] m; from the folder: dt {inst_folder['dt_s']:.3f} s, "
              f"lever arm {inst_folder['lever_arm_m']}")
        print("PASS: every data tool gives the CSV's result on the bag, the MCAP and the db3")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
