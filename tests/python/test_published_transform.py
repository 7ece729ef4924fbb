"""The transform dvl_infer publishes, used as tf2 uses it on data written by another
implementation (issue 39). One simulated lawnmower (dvl_simulate, the DVL misaligned by
[2, -1.5, 3] deg) is written by Foxglove's MCAP writer and CDR serializer (tests/node/recording.mjs)
in three forms of its DVL, each with the odometry in base_link (FLU):
  dvl-frd       marine_acoustic_msgs/Dvl in dvl_link, the DVL's own FRD axes, no /tf_static;
  twist-flu-tf  a twist in dvl_link in FLU axes, /tf_static stating no turn;
  dvl-yaw45     Dvl in dvl_link, the DVL turned by a further 45 deg of yaw, /tf_static stating it.
For each, dvl_infer (installation terms off) estimates on the log and corrects it; then
tests/node/check_transform.mjs reads the raw DVL messages and the corrected topic with Foxglove's
reader, turns the raw velocities by the quaternion of estimate.json's static_transform_publisher
(tf2's setRPY and quatRotate) with the estimate's scale and bias, and must meet the corrected
topic to 1e-6 m/s. And the MCAP's T_d_to_b must be the one of the same data read as an A-KIT folder
(FRD), turned to the log's frames (P T for FRD axes, P T P for FLU, P T Rz(45 deg)), to 0.5 deg.
And ROS 1 (bags of Python's rosbag, tests/python/make_bags.py, the same run): the DVL twist in
dvl_link in its own FRD axes with no /tf_static and no flag is refused, naming --dvl-frame and
dvl_link; with /tf_static's half turn base_link -> dvl_link it gives, with no flag, the estimate
of --dvl-frame frd, to 0.5 deg.

    /usr/bin/python3 tests/python/test_published_transform.py --bin-dir build/bin --source-dir . \
        [--out docs/results/frames/published_transform.json]

Exits 77 (CTest: skipped) without node, Foxglove's libraries or Python's rosbag, except under
CI=true.
"""
import argparse
import json
import math
import os
import shutil
import sys
import tempfile

import numpy as np

from harness import fail, need_modules, need_node, run

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from write_json import write_json  # noqa: E402

P = np.diag([1.0, -1.0, -1.0])
C45, S45 = math.cos(math.pi / 4), math.sin(math.pi / 4)
RZ45 = np.array([[C45, -S45, 0.0], [S45, C45, 0.0], [0.0, 0.0, 1.0]])
# form -> (DVL topic, the folder's T turned to the form's frames: body FLU, the DVL as logged)
FORMS = {"dvl-frd": ("/dvl/data", lambda T: P @ T),
         "twist-flu-tf": ("/dvl/twist", lambda T: P @ T @ P),
         "dvl-yaw45": ("/dvl/data", lambda T: P @ T @ RZ45)}


def geodesic_deg(a, b):
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def infer(bin_dir, work, calib, tag, extra=()):
    out = os.path.join(work, "infer_" + tag)
    run([os.path.join(bin_dir, "dvl_infer"), "--calib", calib, "--method", "physics", "--sensor",
         "simulated", "--threads", "1", "--calib-window-s", "100", "--install", "none", "--out", out,
         *extra], work)
    with open(os.path.join(out, "estimate.json")) as f:
        return out, json.load(f)


def ros1(bin_dir, src, work):
    """The ROS 1 bags: refused without a stated frame, read right with /tf_static's half turn."""
    make = ["/usr/bin/python3", os.path.join(src, "tests", "python", "make_bags.py"), "sim", "1"]
    run(make + ["frd.bag", "--dvl-axes", "frd"], work)
    run(make + ["tf.bag", "--dvl-axes", "frd", "--tf-static", "half-turn"], work)
    r = run([os.path.join(bin_dir, "dvl_infer"), "--calib", "frd.bag", "--method", "physics", "--sensor",
             "simulated", "--threads", "1", "--install", "none", "--out", "refused"], work, expect_ok=False)
    if r.returncode == 0 or "--dvl-frame" not in r.stderr or "'dvl_link'" not in r.stderr:
        fail(f"frd.bag without /tf_static and --dvl-frame: expected a refusal naming --dvl-frame and "
             f"dvl_link, got exit {r.returncode}: {r.stderr[-600:]}")
    if os.path.exists(os.path.join(work, "refused", "estimate.json")):
        fail("frd.bag refused, yet an estimate.json was written")
    _, flag = infer(bin_dir, work, "frd.bag", "bag_flag", ("--dvl-frame", "frd"))
    _, by_tf = infer(bin_dir, work, "tf.bag", "bag_tf")
    angle = geodesic_deg(np.array(by_tf["T_d_to_b"]), np.array(flag["T_d_to_b"]))
    refusal = [line for line in r.stderr.splitlines() if "dvl_link" in line][-1].split("[error] ", 1)[-1]
    print(f"ROS 1: frd.bag refused ({refusal.strip()[:120]}...); tf.bag with no flag against "
          f"--dvl-frame frd: {angle:.2e} deg, mounting from {by_tf['nominal_mounting']['source']}")
    if angle > 0.5:
        fail(f"tf.bag: {angle:.3f} deg from the --dvl-frame frd estimate (target 0.5)")
    if by_tf["nominal_mounting"]["source"] != "/tf_static base_link -> dvl_link":
        fail("tf.bag: the mounting was not taken from /tf_static: " + str(by_tf["nominal_mounting"]))
    return {"refused_exit": r.returncode, "refusal": refusal.strip(), "tf_vs_flag_deg": angle,
            "nominal_mounting": by_tf["nominal_mounting"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--out", help="write the figures to this JSON file")
    a = ap.parse_args()
    bin_dir, src = os.path.abspath(a.bin_dir), os.path.abspath(a.source_dir)
    node_dir = need_node(src)
    need_modules("rosbag", "tf2_msgs.msg")
    work = tempfile.mkdtemp(prefix="dvlinit_published_transform_")
    try:
        run([os.path.join(bin_dir, "dvl_simulate"), "--scenario", "lawnmower", "--duration-s", "300",
             "--dvl-misalign-deg", "2,-1.5,3", "--dvl-noise-std", "0.005", "--seed", "9", "--out",
             "sim"], work)
        _, folder = infer(bin_dir, work, os.path.join("sim", "Trajectory1"), "folder")
        T_folder = np.array(folder["T_d_to_b"])
        results = {}
        for form, (topic, turned) in FORMS.items():
            mcap = form + ".mcap"
            run(["node", os.path.join(node_dir, "recording.mjs"), "sim", "1", mcap, "-", form], work)
            out, est = infer(bin_dir, work, mcap, form, ("--dvl-topic", topic, "--apply", mcap))
            angle = geodesic_deg(np.array(est["T_d_to_b"]), turned(T_folder))
            r = run(["node", os.path.join(node_dir, "check_transform.mjs"), os.path.join(work, mcap),
                     topic, os.path.join(out, "estimate.json"),
                     os.path.join(out, form + "_corrected.mcap"), "1e-6"], work)
            check = json.loads(r.stdout.strip().splitlines()[-1])
            results[form.replace("-", "_")] = {"dvl_axes": est["dvl_axes"], "T_d_to_b_vs_folder_deg": angle,
                             "euler_deg": est["euler_deg"], **check}
            print(f"{form}: dvl_axes {est['dvl_axes']}, euler {np.round(est['euler_deg'], 3)} deg, "
                  f"T_d_to_b against the folder's {angle:.4f} deg, raw DVL through the published "
                  f"transform against the corrected topic: max {check['max_abs_mps']:.2e} m/s over "
                  f"{check['messages']} messages")
            if angle > 0.5:
                fail(f"{form}: T_d_to_b is {angle:.3f} deg from the folder's, turned (target 0.5)")
        results["ros1"] = ros1(bin_dir, src, work)
        print(json.dumps(results))
        if a.out:
            write_json(a.out, {"meta": {"command": "/usr/bin/python3 tests/python/test_published_transform.py "
                                                   "--bin-dir build/bin --source-dir . --out " + a.out,
                                        "targets": {"T_d_to_b_vs_folder_deg": 0.5, "max_abs_mps": 1e-6,
                                                    "ros1_tf_vs_flag_deg": 0.5}},
                               "forms": results})
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
