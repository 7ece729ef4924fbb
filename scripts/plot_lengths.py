#!/usr/bin/python3
"""The error against the window length (dvl_consistency --window-s 25,100,300): per method, the RMS
error of each term (top) and its mean (error / sigma)^2 (bottom, the band [0.8, 1.25] shaded),
against the calibration window's length. Writes lengths.png beside LENGTHS_JSON.

  /usr/bin/python3 scripts/plot_lengths.py docs/results/consistency/sim_current_lengths/lengths.json
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UNITS = {"roll": (1, "deg"), "pitch": (1, "deg"), "yaw": (1, "deg"), "k_x": (100, "%"), "k_y": (100, "%"),
         "k_z": (100, "%"), "b_x": (1000, "mm/s"), "b_y": (1000, "mm/s"), "b_z": (1000, "mm/s"),
         "dt": (1, "s"), "l_x": (1, "m"), "l_y": (1, "m"), "l_z": (1, "m")}
GROUPS = [("rotation [deg]", ["roll", "pitch", "yaw"]), ("scale [%]", ["k_x", "k_y", "k_z"]),
          ("bias [mm/s]", ["b_x", "b_y", "b_z"]), ("installation [s, m]", ["dt", "l_x", "l_y", "l_z"])]


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_lengths.py LENGTHS_JSON")
    path = sys.argv[1]
    data = json.load(open(path))
    lengths = [p["window_s"] for p in data]
    methods = []
    for p in data:
        for m in p["methods"]:
            if m not in methods:
                methods.append(m)
    fig, axes = plt.subplots(2 * len(methods), len(GROUPS), figsize=(4 * len(GROUPS), 3.2 * 2 * len(methods)),
                             squeeze=False)
    for r, m in enumerate(methods):
        for c, (title, terms) in enumerate(GROUPS):
            top, bottom = axes[2 * r][c], axes[2 * r + 1][c]
            for t in terms:
                rms, z2, ls = [], [], []
                for w, p in zip(lengths, data):
                    s = p["methods"].get(m, {}).get("terms", {}).get(t)
                    if s and s["rms_error"] is not None:
                        ls.append(w)
                        rms.append(s["rms_error"] * UNITS[t][0])
                        z2.append(s["mean_z2"])
                if ls:
                    top.plot(ls, rms, "o-", label=t)
                    bottom.plot(ls, z2, "o-", label=t)
            top.set_title(f"{m}: {title}")
            top.set_xscale("log")
            top.set_ylabel("RMS error")
            bottom.axhspan(0.8, 1.25, color="0.9")
            bottom.set_xscale("log")
            bottom.set_ylabel("mean z^2")
            bottom.set_xlabel("window [s]")
            for ax in (top, bottom):
                ax.set_xticks(lengths)
                ax.set_xticklabels([f"{w:g}" for w in lengths])
                if ax.get_legend_handles_labels()[0]:
                    ax.legend(fontsize=7)
    fig.tight_layout()
    out = os.path.join(os.path.dirname(path), "lengths.png")
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=80)
    os.replace(tmp, out)
    print(out)


if __name__ == "__main__":
    main()
