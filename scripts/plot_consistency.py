#!/usr/bin/python3
"""Figures of a consistency.json (eval/consistency.hpp: consistency_json).

  /usr/bin/python3 scripts/plot_consistency.py runs/consistency/consistency.json [--out DIR]

Writes, into --out (default: the folder of the JSON file):
  z_histograms.png  per term (3 x 3 panels), the density of z = error / sigma of every method
                    (its z_histogram, bins of 0.25 over [-5, 5)) with the standard normal
                    density that right sigmas give; the legend counts the z outside [-5, 5);
  sbc_ranks.png     per term, the SBC histogram of the rank of the truth among the posterior
                    draws of every method, as counts over the counts uniform ranks would give
                    (1 for right sigmas; a hump in the middle: sigmas too wide; a U: too narrow;
                    a slope: a bias), with the band of 95 % of uniform histograms.
Each file is written to a temporary file in the target folder and renamed, so a failure leaves
the previous figure. Prints the paths written. Uses Debian's matplotlib with the Agg backend.
"""
import argparse
import json
import math
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TERMS = ["roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z"]


def save(fig, path):
    """Writes the figure to a temporary file beside path, then renames it onto path."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".plot_consistency.", suffix=".png", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, dpi=120, bbox_inches="tight", format="png")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it 0600; a figure is for everyone
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    print(path)


def panels():
    fig, axes = plt.subplots(3, 3, figsize=(12, 9))
    return fig, [ax for row in axes for ax in row]


def unit_label(term, stats):
    unit = stats.get("unit", "")
    return f"{term} [{unit}]" if unit else term


def z_histograms(report, path):
    fig, axes = panels()
    normal_x = [-5 + 0.05 * i for i in range(201)]
    normal_y = [math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi) for x in normal_x]
    for ax, term in zip(axes, TERMS):
        ax.plot(normal_x, normal_y, color="k", lw=1.2, ls="--", label="N(0, 1)")
        for k, (name, method) in enumerate(report["methods"].items()):
            t = method["terms"][term]
            h = t["z_histogram"]
            if t["count"] == 0:
                continue
            width = h["bin_width"]
            edges = [h["lo"] + width * i for i in range(len(h["counts"]) + 1)]
            density = [c / (t["count"] * width) for c in h["counts"]]
            outside = h["underflow"] + h["overflow"]
            label = f"{name} (n={t['count']}" + (f", {outside} outside" if outside else "") + ")"
            ax.stairs(density, edges, label=label, lw=1.2, color=f"C{k}")
        ax.set_title(f"{term}: z = error / sigma", fontsize=9)
        ax.set_xlim(-5, 5)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
    fig.suptitle(report.get("meta", {}).get("title", "Consistency") + ": z per term", fontsize=11)
    fig.tight_layout()
    save(fig, path)


def rank_shares(samples, bins):
    """Share of the ranks 0..samples in each bin (equal when samples + 1 is a multiple of bins)."""
    levels = samples + 1
    shares = [0.0] * bins
    for rank in range(levels):
        shares[rank * bins // levels] += 1.0 / levels
    return shares


def sbc_ranks(report, path):
    fig, axes = panels()
    for ax, term in zip(axes, TERMS):
        smallest = None  # (expected count, share) of the least filled bin of any method
        for k, (name, method) in enumerate(report["methods"].items()):
            t = method["terms"][term]
            hist = t["sbc"]["histogram"]
            if t["count"] == 0 or not hist:
                continue
            shares = rank_shares(method["sbc_samples"], len(hist))
            ratio = [c / (s * t["count"]) for c, s in zip(hist, shares)]
            edges = [i / len(hist) for i in range(len(hist) + 1)]
            p = t["sbc"]["p"]
            ax.stairs(ratio, edges, label=f"{name} (p={p:.2g})" if p is not None else name, lw=1.2,
                      color=f"C{k}", baseline=None)
            if smallest is None or min(shares) * t["count"] < smallest[0]:
                smallest = (min(shares) * t["count"], min(shares))
        ax.axhline(1.0, color="k", lw=0.8)
        if smallest and smallest[0] > 0:
            # A bin of a uniform histogram is binomial, about N(E, E (1 - share)): 1.96 sd of E.
            expected, share = smallest
            half = 1.96 * math.sqrt(expected * (1 - share)) / expected
            ax.axhspan(1 - half, 1 + half, color="0.85", zorder=0, label="95 % of uniform")
        ax.set_title(f"{term}: SBC rank / (L + 1)", fontsize=9)
        ax.set_xlim(0, 1)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
    fig.suptitle(report.get("meta", {}).get("title", "Consistency") + ": SBC ranks per term",
                 fontsize=11)
    fig.tight_layout()
    save(fig, path)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("json", help="consistency.json (consistency_json)")
    parser.add_argument("--out", help="folder of the figures (default: the JSON's folder)")
    args = parser.parse_args()
    try:
        with open(args.json) as f:
            report = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"plot_consistency: cannot read {args.json}: {e}")
    if not isinstance(report, dict) or not isinstance(report.get("methods"), dict):
        sys.exit(f"plot_consistency: {args.json}: expected an object with 'methods', "
                 "as consistency_json writes")
    out = args.out or os.path.dirname(os.path.abspath(args.json))
    if not os.path.isdir(out):
        sys.exit(f"plot_consistency: --out {out}: expected an existing folder")
    try:
        z_histograms(report, os.path.join(out, "z_histograms.png"))
        sbc_ranks(report, os.path.join(out, "sbc_ranks.png"))
    except KeyError as e:
        sys.exit(f"plot_consistency: {args.json}: missing key {e} (not a consistency.json?)")


if __name__ == "__main__":
    main()
