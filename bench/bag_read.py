#!/usr/bin/python3
"""Reading a 1-hour mission bag (DVL at 4 Hz, odometry at 50 Hz), dvlinit against Python's rosbag.

Simulates a 3600 s lawnmower (dvl_simulate), writes it as a bag with tests/python/make_bags.py,
then times, side by side and REPEATS times each (median):
  - dvlinit: `dvl_infer --method baseline --calib long.bag` (reads both topics, checks them, cuts
    the calibration window, writes estimate.json), process start included;
  - `dvl_infer --help` alone (LibTorch's process start, to subtract);
  - Python: rosbag.Bag(...).read_messages on the same two topics, every message's stamp and
    velocity into lists (what a Python user's own reader does).
Prints a JSON line with the seconds and the ratio (`--json FILE` also writes it, with the command,
e.g. to docs/results/performance/bag_read.json, where README.md's figures come from). Target:
under 5 s for dvlinit.

    /usr/bin/python3 bench/bag_read.py [--bin-dir build/bin] [--repeats 3] [--work DIR] [--json FILE]
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def timed(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def python_read(bag_file):
    import rosbag
    t0 = time.perf_counter()
    t, v = [], []
    with rosbag.Bag(bag_file) as b:
        for topic, m, _ in b.read_messages(topics=["/dvl/twist", "/nav/odom"]):
            t.append(m.header.stamp.to_sec())
            lin = m.twist.twist.linear
            v.append((lin.x, lin.y, lin.z))
    return time.perf_counter() - t0, len(t)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bin-dir", default=str(HERE.parent / "build" / "bin"))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--work", default="")
    p.add_argument("--json", default="", help="also write the result to this file (with the command)")
    a = p.parse_args()
    work = Path(a.work or tempfile.mkdtemp(prefix="dvlinit_bagbench_"))
    work.mkdir(parents=True, exist_ok=True)
    bag = work / "long.bag"
    if not bag.exists():
        subprocess.run([f"{a.bin_dir}/dvl_simulate", "--scenario", "lawnmower", "--duration-s", "3600", "--seed", "5",
                        "--out", str(work / "sim")], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        subprocess.run(["/usr/bin/python3", str(HERE.parent / "tests" / "python" / "make_bags.py"), str(work / "sim"), "1",
                        str(bag), "--dvl-rate-hz", "4", "--ref-rate-hz", "50", "--jitter-s", "0.02"], check=True)
    infer = [f"{a.bin_dir}/dvl_infer", "--method", "baseline", "--calib", str(bag), "--out", str(work / "out"),
             "--threads", "1"]
    dv, start, py = [], [], []
    n = 0
    for _ in range(a.repeats):
        dv.append(timed(infer))
        start.append(timed([f"{a.bin_dir}/dvl_infer", "--help"]))
        s, n = python_read(str(bag))
        py.append(s)
    res = {"bag_mb": round(bag.stat().st_size / 1e6, 1), "messages": n,
           "dvl_infer_s": round(statistics.median(dv), 3), "process_start_s": round(statistics.median(start), 3),
           "python_rosbag_read_s": round(statistics.median(py), 3),
           "ratio_python_over_dvlinit": round(statistics.median(py) / statistics.median(dv), 2),
           "target_s": 5.0}
    print(json.dumps(res))
    if a.json:
        out = dict(command="/usr/bin/python3 bench/bag_read.py " + " ".join(sys.argv[1:]), **res)
        tmp = Path(a.json + ".tmp")
        tmp.write_text(json.dumps(out, indent=1) + "\n")
        tmp.replace(a.json)
    return 0 if res["dvl_infer_s"] < 5.0 else 1


if __name__ == "__main__":
    sys.exit(main())
