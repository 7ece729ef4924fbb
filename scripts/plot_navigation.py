#!/usr/bin/python3
"""dvl_navigate's tracks of one trajectory: each method's dead-reckoned track against the log's
position and the integral of its reference velocity (north against east). Writes PNG.

  /usr/bin/python3 scripts/plot_navigation.py NAVIGATION_JSON TRAJECTORY PNG
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_report import save  # noqa: E402


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: plot_navigation.py NAVIGATION_JSON TRAJECTORY PNG")
    nav = json.load(open(sys.argv[1]))
    tid, png = int(sys.argv[2]), sys.argv[3]
    t = [x for x in nav["trajectories"] if x["trajectory"] == tid]
    if not t:
        sys.exit(f"plot_navigation: {sys.argv[1]}: no trajectory {tid}")
    t = t[0]
    fig, ax = plt.subplots(figsize=(6, 6))
    if t["has_position"]:
        ax.plot(t["reference_position"]["east_m"], t["reference_position"]["north_m"], "k-", lw=2,
                label="log's position")
    ax.plot(t["reference_velocity_integral"]["east_m"], t["reference_velocity_integral"]["north_m"], "k--",
            lw=1, label="reference velocity, integrated")
    for name, m in t["methods"].items():
        d = m["against_velocity_integral"]
        ax.plot(m["track"]["east_m"], m["track"]["north_m"], lw=1,
                label=f"{name} (final {d['final_pct']:.2f} % of {d['distance_m']:.0f} m)")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    ax.set_title(f"Trajectory{tid}: dead reckoning per method")
    fig.tight_layout()
    save(fig, png)  # through a temporary file renamed into place
    return 0


if __name__ == "__main__":
    sys.exit(main())
