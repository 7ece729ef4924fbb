#!/usr/bin/python3
"""dvl_watch's watch.json drawn: per term group, the sigma against the window's length (sigma (a)
where the estimate gives it), each target a dashed line and each event a dot. Writes PNG (default:
watch.png beside the JSON).

  /usr/bin/python3 scripts/plot_watch.py OUT/watch.json [PNG]
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_report import save  # noqa: E402

GROUPS = [("rotation [deg]", ["roll", "pitch", "yaw"]), ("scale [%]", ["k_x", "k_y", "k_z"]),
          ("bias [mm/s]", ["b_x", "b_y", "b_z"]), ("time offset [s], lever arm [m]", ["dt", "l_x", "l_y", "l_z"])]


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit("usage: plot_watch.py WATCH_JSON [PNG]")
    path = sys.argv[1]
    png = sys.argv[2] if len(sys.argv) == 3 else os.path.join(os.path.dirname(path), "watch.png")
    w = json.load(open(path))
    t = [r["t_s"] for r in w["reports"]]
    targets = {x["term"]: x for x in w.get("targets", [])}
    fig, axes = plt.subplots(len(GROUPS), 1, figsize=(7, 9), sharex=True)
    for ax, (title, terms) in zip(axes, GROUPS):
        for term in terms:
            s = [r["terms"][term]["sigma"] for r in w["reports"]]
            if all(v is None for v in s):
                continue
            line, = ax.plot(t, [float("nan") if v is None else v for v in s], label=term)
            if term in targets:
                x = targets[term]
                ax.axhline(x["sigma"], color=line.get_color(), ls="--", lw=0.8)
                if x["reached_at_s"] is not None:
                    ax.plot([x["reached_at_s"]], [x["sigma"]], "o", color=line.get_color())
        ax.set_yscale("log")
        ax.set_ylabel(title)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("window length [s]")
    fig.suptitle(f"{os.path.basename(w['log'])}: sigma against time ({w['method']}; dashed: targets)")
    fig.tight_layout()
    save(fig, png)  # through a temporary file renamed into place
    return 0


if __name__ == "__main__":
    sys.exit(main())
