#!/usr/bin/python3
"""Turns a dvl_benchmark report folder into PNG figures.

  /usr/bin/python3 scripts/plot_report.py REPORT_DIR [--out DIR]

Writes, into --out (default: REPORT_DIR):
  improvement.png        improvement of `full` over `baseline` per ETC (as the seed
                         paper's improvement figure), or VRMSE per method and ETC
                         when the report has no `full` row;
  vrmse_vs_window.png    VRMSE and alignment error against the calibration window
                         length (when the report has sweep.json);
  error_timeseries.png   |v_b_gt - v_hat| over time on one evaluation trajectory
                         per method (timeseries.csv).
Uses Debian's matplotlib (python3-matplotlib) with the Agg backend.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png")
    os.replace(tmp, path)
    plt.close(fig)
    print("wrote", path)


def improvement(report, out):
    etcs = [e["name"] for e in report["etcs"]]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if "improvement_pct" in report:
        ours = [report["improvement_pct"][n] for n in etcs] + [report["improvement_pct"]["average"]]
        seed = report.get("seed_paper", {})
        seed_full, seed_base = seed.get("full", {}), seed.get("baseline", {})
        labels = etcs + ["average"]
        x = range(len(labels))
        ax.bar([i - 0.2 for i in x], ours, 0.4, label="dvlinit (full vs baseline)")
        paper = [100 * (seed_base[n] - seed_full[n]) / seed_base[n] if n in seed_base else 0 for n in labels]
        ax.bar([i + 0.2 for i in x], paper, 0.4, label="seed paper", alpha=0.6)
        ax.set_xticks(list(x))
        ax.set_xticklabels(labels)
        ax.set_ylabel("VRMSE improvement [%]")
        ax.axhline(0, color="k", lw=0.5)
    else:
        methods = report["methods"]
        width = 0.8 / len(methods)
        for k, m in enumerate(methods):
            ax.bar([i + k * width for i in range(len(etcs))],
                   [e["methods"][m]["vrmse_mean"] for e in report["etcs"]], width, label=m)
        ax.set_xticks([i + 0.4 - width / 2 for i in range(len(etcs))])
        ax.set_xticklabels(etcs)
        ax.set_ylabel("VRMSE [m/s]")
    ax.legend(fontsize=8)
    ax.set_title("Calibration window %g s, %d repeats" % (report["window_s"], report["repeats"]))
    save(fig, os.path.join(out, "improvement.png"))


def sweep(path, out):
    with open(path) as f:
        points = json.load(f)
    methods = []
    for p in points:
        for m in p["average"]:
            if m not in methods:
                methods.append(m)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.5))
    for m in methods:
        xs = [p["window_s"] for p in points if m in p["average"]]
        a1.plot(xs, [p["average"][m]["vrmse_mean"] for p in points if m in p["average"]], "o-", label=m)
        ys = [(p["window_s"], p["average"][m]["align_err_deg"]) for p in points
              if m in p["average"] and "align_err_deg" in p["average"][m] and m != "oracle"]
        if ys:
            a2.plot([y[0] for y in ys], [y[1] for y in ys], "o-", label=m)
    for a, lab in ((a1, "VRMSE [m/s]"), (a2, "alignment error [deg]")):
        a.set_xscale("log")
        a.set_xlabel("calibration window [s]")
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    save(fig, os.path.join(out, "vrmse_vs_window.png"))


def timeseries(path, out):
    with open(path) as f:
        title = f.readline().lstrip("# ").strip()
        header = f.readline().strip().split(",")
        rows = [[float(v) for v in line.split(",")] for line in f if line.strip()]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    t = [r[0] for r in rows]
    for k, m in enumerate(header[1:], start=1):
        ax.plot(t, [r[k] for r in rows], lw=0.8, label=m)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|v_b_gt - v_hat| [m/s]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, os.path.join(out, "error_timeseries.png"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("report_dir")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    out = args.out or args.report_dir
    path = os.path.join(args.report_dir, "report.json")
    if not os.path.exists(path):
        sys.exit("plot_report: %s: expected a report.json from dvl_benchmark, none exists" % path)
    os.makedirs(out, exist_ok=True)
    with open(path) as f:
        report = json.load(f)
    improvement(report, out)
    if os.path.exists(os.path.join(args.report_dir, "sweep.json")):
        sweep(os.path.join(args.report_dir, "sweep.json"), out)
    if os.path.exists(os.path.join(args.report_dir, "timeseries.csv")):
        timeseries(os.path.join(args.report_dir, "timeseries.csv"), out)


if __name__ == "__main__":
    main()
