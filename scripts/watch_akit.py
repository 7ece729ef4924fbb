#!/usr/bin/python3
"""dvl_watch on each A-KIT trajectory from its start (issue 40): the window length at which each
term's sigma (a) reaches its target (yaw, pitch and roll 0.5 deg, k_x 0.2 %, or "not reached"),
a report every 5 s of data, the default method (full, the installation posterior with ResAlignNet
fused in). Writes OUT (JSON, through scripts/write_json.py) with per trajectory the targets'
times and the watch's wall time, and watch_TrajectoryN.png beside it for --plot N
(scripts/plot_watch.py).

  /usr/bin/python3 scripts/watch_akit.py --data ../shared/data/akit --bin-dir build/bin \\
      --out docs/results/watch/akit.json
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from write_json import write_json  # noqa: E402

TARGETS = "yaw=0.5,pitch=0.5,roll=0.5,k_x=0.2"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--bin-dir", default="build/bin")
    ap.add_argument("--out", required=True)
    ap.add_argument("--trajectories", default="1,2,3,4,5,6,7,8,9,10")
    ap.add_argument("--every-s", type=float, default=5.0)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--plot", type=int, default=2, help="the trajectory whose sigma-against-time PNG is kept")
    a = ap.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    rows = []
    with tempfile.TemporaryDirectory(prefix="dvlinit_watch_akit_") as work:
        for tid in [int(x) for x in a.trajectories.split(",")]:
            out = os.path.join(work, f"T{tid}")
            t0 = time.perf_counter()
            r = subprocess.run([os.path.join(a.bin_dir, "dvl_watch"), "--calib",
                                os.path.join(a.data, f"Trajectory{tid}"), "--every-s", str(a.every_s),
                                "--targets", TARGETS, "--threads", str(a.threads), "--out", out],
                               capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                sys.exit(f"watch_akit: dvl_watch on trajectory {tid} exited {r.returncode}:\n{r.stderr[-2000:]}")
            with open(os.path.join(out, "watch.json")) as f:
                w = json.load(f)
            if tid == a.plot:
                os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
                png = os.path.join(os.path.dirname(os.path.abspath(a.out)), f"watch_Trajectory{tid}.png")
                subprocess.run(["/usr/bin/python3", os.path.join(here, "plot_watch.py"),
                                os.path.join(out, "watch.json"), png], check=True)
            rows.append({"trajectory": tid, "log_s": w["windows_s"], "reports": len(w["reports"]),
                         "wall_s": wall, "wall_per_report_s": wall / max(1, len(w["reports"])),
                         "complete": w["complete"],
                         "reached_at_s": {t["term"]: t["reached_at_s"] for t in w["targets"]},
                         "reached_text": {t["term"]: "-" if t["reached_at_s"] is None else "%.0f" % t["reached_at_s"]
                                          for t in w["targets"]},
                         "final_sigma": {t["term"]: w["reports"][-1]["terms"][t["term"]]["sigma"]
                                         for t in w["targets"]}})
            reached = ", ".join(f"{k} {'%.0f s' % v if v is not None else 'not reached'}"
                                for k, v in rows[-1]["reached_at_s"].items())
            print(f"Trajectory{tid}: {reached} ({w['windows_s']:.0f} s of data, {wall:.1f} s)")
    terms = [t.split("=")[0] for t in TARGETS.split(",")]
    write_json(a.out, {"meta": {"command": "/usr/bin/python3 scripts/watch_akit.py --data ../shared/data/akit "
                                           "--bin-dir build/bin --out " + a.out,
                                "targets": TARGETS, "every_s": a.every_s, "method": "full",
                                "sigma": "a (this log)"},
                       "trajectories": rows,
                       "reached": {t: sum(1 for r in rows if r["reached_at_s"][t] is not None) for t in terms},
                       "count": len(rows)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
