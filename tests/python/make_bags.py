#!/usr/bin/python3
"""Writes ROS 1 bags (and `rostopic echo -p`-style CSVs) from a data folder in the A-KIT layout,
as a vehicle would log them, for dvl_infer's bag tests and the bad-input table.

The DVL column of TrajectoryN/DVL_trajectoryN.csv is the DVL-frame velocity (FRD), the reference
REF_trajectoryN.csv (dvl_noise writes it) or else the GT body velocity (FRD); a bag holds both in
REP-103 axes (forward-left-up: y and z negated):
  - DVL: geometry_msgs/TwistWithCovarianceStamped on /dvl/twist, in FLU with frame_id base_link
    (the body's axes; or, with --dvl-axes frd, in the DVL's own axes, x forward and z down, as a
    driver following marine_acoustic_msgs/Dvl's convention publishes it, with frame_id dvl_link;
    --frame-id names another), at the log's
    stamps plus a uniform jitter of +-JITTER s (seeded), or resampled to --dvl-rate-hz (linear);
    dropouts (--dropout START,LENGTH, repeatable) remove its messages there;
  - reference: nav_msgs/Odometry on /nav/odom, child_frame_id base_link, at --ref-rate-hz (linear
    interpolation of the 1 Hz reference), with the body rates from the GT attitude as its twist's
    angular part;
  - with --tf-static half-turn, /tf_static (tf2_msgs/TFMessage, latched at the first stamp):
    base_link -> the DVL's frame id, a half turn about x (the FRD axes of a DVL in an FLU body)
    at (0.5, 0, -0.3) m; with identity, no turn at that position; none (the default) writes none.

    make_bags.py DATA_DIR TRAJECTORY OUT.bag [--jitter-s 0.04] [--dropout 100,7] [--dvl-rate-hz 4]
        [--ref-rate-hz 10] [--seed 1] [--csv-prefix PREFIX] [--duration-s S] [--start-s 1000]
        [--dvl-axes flu|frd] [--frame-id ID] [--tf-static none|identity|half-turn]

With --csv-prefix it also writes PREFIX.csv (the DVL) and PREFIX_odom.csv (the odometry) in the
layout of `rostopic echo -b BAG -p TOPIC` (columns %time, field.header.stamp [ns], ...), which
configs/csv_map_rostopic.toml reads.
"""
import argparse
import csv
import math
import random
import sys
from pathlib import Path

import rosbag
import rospy
from geometry_msgs.msg import TransformStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage


def read_table(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) for x in r] for r in rows[1:] if r]


def rot(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def matT_vec(m, v):
    return [sum(m[r][c] * v[r] for r in range(3)) for c in range(3)]


def body_rates(att, t):
    """Body rates from the attitude by central differences of C(t_a)^T C(t_b) (small angles)."""
    out = []
    for i in range(len(att)):
        a, b = max(0, i - 1), min(len(att) - 1, i + 1)
        ca, cb = rot(*att[a]), rot(*att[b])
        m = [[sum(ca[k][r] * cb[k][c] for k in range(3)) for c in range(3)] for r in range(3)]
        dt = t[b] - t[a]
        out.append([(m[2][1] - m[1][2]) / 2 / dt, (m[0][2] - m[2][0]) / 2 / dt, (m[1][0] - m[0][1]) / 2 / dt])
    return out


def interp(t, ts, vs):
    """Linear interpolation of rows vs at t (clamped to the ends)."""
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    lo, hi = 0, len(ts) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    a = (t - ts[lo]) / (ts[hi] - ts[lo])
    return [(1 - a) * vs[lo][k] + a * vs[hi][k] for k in range(3)]


def flu(v):
    return [v[0], -v[1], -v[2]]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data")
    p.add_argument("trajectory", type=int)
    p.add_argument("out")
    p.add_argument("--jitter-s", type=float, default=0.0)
    p.add_argument("--dropout", action="append", default=[], help="START,LENGTH [s] after the first stamp")
    p.add_argument("--dvl-rate-hz", type=float, default=0.0, help="resample the DVL to this rate (0: its own stamps)")
    p.add_argument("--ref-rate-hz", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--start-s", type=float, default=1000.0, help="ROS time of the first stamp [s]")
    p.add_argument("--csv-prefix", default="")
    p.add_argument("--dvl-axes", choices=["flu", "frd"], default="flu",
                   help="the axes of the DVL twist: flu (REP-103, as the body) or frd (the DVL's own)")
    p.add_argument("--frame-id", default="",
                   help="the DVL twist's frame_id (default: base_link for flu, dvl_link for frd)")
    p.add_argument("--tf-static", choices=["none", "identity", "half-turn"], default="none",
                   help="write /tf_static base_link -> the DVL's frame (none: no /tf_static)")
    p.add_argument("--duration-s", type=float, default=0.0, help="repeat the log until this long (0: as it is)")
    a = p.parse_args()

    d = Path(a.data) / f"Trajectory{a.trajectory}"
    _, dvl_rows = read_table(d / f"DVL_trajectory{a.trajectory}.csv")
    _, gt_rows = read_table(d / f"GT_trajectory{a.trajectory}.csv")
    t = [r[0] for r in dvl_rows]
    dvl = [r[1:4] for r in dvl_rows]
    att = [r[7:10] for r in gt_rows]
    ref_file = d / f"REF_trajectory{a.trajectory}.csv"
    if ref_file.exists():
        ref = [r[1:4] for r in read_table(ref_file)[1]]
    else:
        ref = [matT_vec(rot(*r[7:10]), r[4:7]) for r in gt_rows]
    omega = body_rates(att, t)
    period = t[-1] - t[0] + (t[1] - t[0])
    if a.duration_s > 0:  # repeat the log (a long bag for the reading benchmark)
        reps = int(math.ceil(a.duration_s / period))
        t = [ti + k * period for k in range(reps) for ti in t[: len(dvl_rows)]]
        dvl, ref, omega = dvl * reps, ref * reps, omega * reps

    rng = random.Random(a.seed)
    drops = [tuple(float(x) for x in s.split(",")) for s in a.dropout]
    t0 = t[0]
    if a.dvl_rate_hz > 0:
        n = int((t[-1] - t[0]) * a.dvl_rate_hz) + 1
        dvl_t = [t0 + i / a.dvl_rate_hz for i in range(n)]
        dvl_v = [interp(x, t, dvl) for x in dvl_t]
    else:
        dvl_t, dvl_v = list(t), list(dvl)
    frame_id = a.frame_id or ("base_link" if a.dvl_axes == "flu" else "dvl_link")
    bag = rosbag.Bag(a.out, "w")
    if a.tf_static != "none":
        x = TransformStamped()
        x.header.stamp = rospy.Time.from_sec(a.start_s)
        x.header.frame_id = "base_link"
        x.child_frame_id = frame_id
        x.transform.translation.x, x.transform.translation.y, x.transform.translation.z = 0.5, 0.0, -0.3
        q = x.transform.rotation
        q.x, q.y, q.z, q.w = (1.0, 0.0, 0.0, 0.0) if a.tf_static == "half-turn" else (0.0, 0.0, 0.0, 1.0)
        bag.write("/tf_static", TFMessage(transforms=[x]), x.header.stamp)
    dvl_csv, odom_csv = [], []
    seq = 0
    for ti, v in zip(dvl_t, dvl_v):
        rel = ti - t0
        if any(s <= rel < s + length for s, length in drops):
            continue
        stamp = a.start_s + rel + (rng.uniform(-a.jitter_s, a.jitter_s) if a.jitter_s > 0 else 0.0)
        m = TwistWithCovarianceStamped()
        m.header.seq = seq
        m.header.stamp = rospy.Time.from_sec(stamp)
        m.header.frame_id = frame_id
        vf = flu(v) if a.dvl_axes == "flu" else list(v)
        m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = vf
        cov = [0.0] * 36
        for k in range(3):
            cov[7 * k] = 1e-4
        m.twist.covariance = cov
        bag.write("/dvl/twist", m, m.header.stamp)
        dvl_csv.append((m.header.stamp.to_nsec(), vf))
        seq += 1
    n_ref = int((t[-1] - t[0]) * a.ref_rate_hz) + 1
    for j in range(n_ref):
        tj = t0 + j / a.ref_rate_hz
        o = Odometry()
        o.header.seq = j
        o.header.stamp = rospy.Time.from_sec(a.start_s + (tj - t0))
        o.header.frame_id = "odom"
        o.child_frame_id = "base_link"
        vf = flu(interp(tj, t, ref))
        wf = flu(interp(tj, t, omega))
        o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z = vf
        o.twist.twist.angular.x, o.twist.twist.angular.y, o.twist.twist.angular.z = wf
        o.pose.pose.orientation.w = 1.0
        bag.write("/nav/odom", o, o.header.stamp)
        odom_csv.append((o.header.stamp.to_nsec(), vf, wf))
    bag.close()
    if a.csv_prefix:
        with open(a.csv_prefix + ".csv", "w") as f:
            f.write("%time,field.header.seq,field.header.stamp,field.header.frame_id,"
                    "field.twist.twist.linear.x,field.twist.twist.linear.y,field.twist.twist.linear.z\n")
            for i, (ns, v) in enumerate(dvl_csv):
                f.write(f"{ns},{i},{ns},{frame_id},{v[0]!r},{v[1]!r},{v[2]!r}\n")
        with open(a.csv_prefix + "_odom.csv", "w") as f:
            f.write("%time,field.header.seq,field.header.stamp,field.header.frame_id,field.child_frame_id,"
                    "field.twist.twist.linear.x,field.twist.twist.linear.y,field.twist.twist.linear.z,"
                    "field.twist.twist.angular.x,field.twist.twist.angular.y,field.twist.twist.angular.z\n")
            for i, (ns, v, w) in enumerate(odom_csv):
                f.write(f"{ns},{i},{ns},odom,base_link,{v[0]!r},{v[1]!r},{v[2]!r},{w[0]!r},{w[1]!r},{w[2]!r}\n")
    print(f"{a.out}: {seq} DVL messages, {n_ref} odometry messages", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
