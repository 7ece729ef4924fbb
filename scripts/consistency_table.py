#!/usr/bin/python3
"""Mean (error/sigma)^2 and mean error/sigma per term, every family and method, from the
consistency files that scripts/results.sh writes (dvl_consistency, and dvl_benchmark
--consistency-draws for the public split's calibration window); the truth drawn from the
profile's prior ranges (PROTOCOL section 5a).

  /usr/bin/python3 scripts/consistency_table.py [RESULTS_DIR] [--out FILE]

Writes FILE (default RESULTS_DIR/consistency/summary.md) atomically and prints it.
"""
import argparse
import json
import os
import sys
import tempfile

TERMS = ["roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z"]
# (label, file under RESULTS_DIR): each family's consistency.json.
FAMILIES = [
    ("simulated default (profile simulated), window 1", "consistency/sim_default/consistency.json"),
    ("A-KIT public split, calibration window 7 (akit)", "public_split/consistency.json"),
    ("A-KIT other roles, calibration window 10 (akit)", "consistency/akit_window10/consistency.json"),
    ("A-KIT windows 2, 7, 10 pooled (akit)", "consistency/akit/consistency.json"),
    ("sim vehicle a, no profile (generic)", "consistency/sim_vehicle_a/consistency.json"),
    ("sim vehicle b, no profile (generic)", "consistency/sim_vehicle_b/consistency.json"),
]


def cell(t):
    if t is None or t.get("mean_z2") is None:
        return "-"
    return f"{t['mean_z2']:.2f} / {t['mean_z']:+.2f}"


def table(results):
    out = ["# Consistency of the stated sigmas, every family", "",
           "Mean (error/sigma)^2 / mean error/sigma per term (1 / 0 for right sigmas), with the true",
           "terms drawn uniformly from the profile's prior ranges (not the fixed ETC tables), 2 noise",
           "realisations each; `-`: the method does not estimate the term. Made by",
           "`scripts/results.sh` (the commands are in each file's `meta.command` or in results.sh),",
           "then `/usr/bin/python3 scripts/consistency_table.py`.", ""]
    for label, rel in FAMILIES:
        path = os.path.join(results, rel)
        if not os.path.exists(path):
            out += [f"## {label}", "", f"(no {rel})", ""]
            continue
        j = json.load(open(path))
        meta = j.get("meta", {})
        out += [f"## {label}", "",
                f"{meta.get('draws', '?')} draws x {meta.get('repeats', '?')} repeats from "
                f"`{meta.get('drawn_from', meta.get('profile', '?'))}`'s ranges; `{rel}`", "",
                "| method | " + " | ".join(TERMS) + " | ANEES all / dof |",
                "|---" * (len(TERMS) + 2) + "|"]
        for name, m in j["methods"].items():
            nees = m["nees"]["all"]
            anees = (f"{nees['anees'] / nees['dof']:.2f} ({'inside' if nees['inside'] else 'outside'})"
                     if nees.get("anees") is not None and nees.get("dof") else "-")
            out.append(f"| {name} | " + " | ".join(cell(m["terms"].get(t)) for t in TERMS) + f" | {anees} |")
        out.append("")
    return "\n".join(out) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="?", default=os.path.join(os.path.dirname(__file__), "..", "docs", "results"))
    p.add_argument("--out", default="")
    a = p.parse_args()
    text = table(a.results)
    out = a.out or os.path.join(a.results, "consistency", "summary.md")
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(out), prefix=".summary.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, out)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
