#!/usr/bin/python3
"""Summary of the truthfulness targets per data family (scripts/families.sh).

Reads OUT/<family>/<table>/report.json and writes OUT/families.md and OUT/families.json:
per family and ETC table, the average VRMSE of full, the oracle and the baseline, full / oracle,
whether full is at most the baseline, the 2-sigma coverage of each of full's 9 terms (its
smallest), the median pitch and yaw sigma, and the largest |k| and |b| of any full estimate.
"""
import json
import sys
from pathlib import Path

TERMS = ["roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z"]
RATIO_TARGET = {"public_split": 1.05}  # every other family: 1.10


def row(family, table, report):
    avg = report["average"]
    full, oracle, base = (avg[m]["vrmse_mean"] for m in ("full", "oracle", "baseline"))
    terms = avg["full"]["terms"]
    cov = terms["coverage_2sigma"]
    coverage = cov["euler_deg"] + cov["k"] + cov["b"]
    med = terms["median_sigma"]["euler_deg"]
    target = RATIO_TARGET.get(family, 1.10)
    worst = min(range(9), key=lambda i: coverage[i])
    return {
        "family": family, "etcs": table, "draws": terms["draws"],
        "full": full, "oracle": oracle, "baseline": base, "physics": avg.get("physics", {}).get("vrmse_mean"),
        "full_over_oracle": full / oracle, "ratio_target": target, "ratio_met": full / oracle <= target,
        "full_at_most_baseline": full <= base,
        "coverage_2sigma": dict(zip(TERMS, coverage)), "min_coverage_term": TERMS[worst],
        "coverage_met": min(coverage) >= 0.90,
        "median_sigma_pitch_deg": med[1], "median_sigma_yaw_deg": med[2],
        "sigma_met": med[1] <= 1.0 and med[2] <= 1.0,
        "max_abs_k_pct": 100 * terms["max_abs_estimate"]["k"], "max_abs_b_mps": terms["max_abs_estimate"]["b"],
        "spurious_free": terms["max_abs_estimate"]["k"] <= 0.02 and terms["max_abs_estimate"]["b"] <= 0.02,
    }


def main():
    out = Path(sys.argv[1])
    rows = []
    for rep in sorted(out.glob("*/*/report.json")):
        rows.append(row(rep.parent.parent.name, rep.parent.name, json.loads(rep.read_text())))
    yes = lambda b: "yes" if b else "**no**"
    md = ["# Truthfulness targets per data family", "",
          "`scripts/families.sh` (averages over the ETCs; coverage over ETC x repeat draws).", "",
          "| family | ETCs | full | oracle | full / oracle (target) | baseline | full <= baseline | "
          "smallest 2-sigma coverage (term) | median sigma pitch / yaw [deg] | max abs k [%] / b [mm/s] |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['family']} | {r['etcs']} | {r['full']:.4f} | {r['oracle']:.4f} | "
                  f"{r['full_over_oracle']:.3f} ({r['ratio_target']:.2f}: {yes(r['ratio_met'])}) | {r['baseline']:.4f} | "
                  f"{yes(r['full_at_most_baseline'])} | {r['coverage_2sigma'][r['min_coverage_term']]:.2f} "
                  f"({r['min_coverage_term']}; {yes(r['coverage_met'])}) | {r['median_sigma_pitch_deg']:.2f} / "
                  f"{r['median_sigma_yaw_deg']:.2f} ({yes(r['sigma_met'])}) | {r['max_abs_k_pct']:.2f} / "
                  f"{1000 * r['max_abs_b_mps']:.2f} ({yes(r['spurious_free'])}) |")
    md.append("")
    md.append("Coverage of every term of `full`:")
    md.append("")
    md.append("| family | ETCs | " + " | ".join(TERMS) + " |")
    md.append("|---|---|" + "---|" * len(TERMS))
    for r in rows:
        md.append(f"| {r['family']} | {r['etcs']} | " + " | ".join(f"{r['coverage_2sigma'][t]:.2f}" for t in TERMS) + " |")
    (out / "families.md").write_text("\n".join(md) + "\n")
    (out / "families.json").write_text(json.dumps(rows, indent=2) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
