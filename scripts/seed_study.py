#!/usr/bin/python3
"""The seed paper as published beside the truthful pipeline, and the window sweep (issue 28).

    /usr/bin/python3 scripts/seed_study.py            # writes docs/results/seed.md and docs/results/seed/

Runs dvl_benchmark (configs/etc_paper.toml, 5 repeats, seed 1):
  public       A-KIT public split (calibration 7, evaluation 2, 8, 9, 10, --sensor akit): every row of
               Tables II and III, and --sweep-window-s 5,10,25 (the networks of each length,
               models/pretrained/window_<W>s, seed/window_<W>s);
  public_dcnet the same with --dcnet-prior, row full only ("full + DCNet prior" of the ablation);
  sim_vehicle_a, sim_vehicle_b  the simulated vehicles no training used (scripts/families.sh
               settings), calibration 1, evaluation 2-5, the same sweep.
Then writes seed.md (Tables II and III, term errors, mean z^2 where a row states sigmas, the
sweep and the targets), seed/summary.json, each run's report.json and sweep.json, and
seed/sweep.png (VRMSE and median roll/pitch/yaw sigma against the window length).
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ETCS = ["ETC1", "ETC2", "ETC3", "ETC4", "ETC5"]
ABLATION = ["baseline", "physics", "full", "full + DCNet prior", "seed_resalign", "seed_full", "oracle"]
SWEEP_ROWS = ["baseline", "physics", "full", "seed_full"]
TERMS = ["roll", "pitch", "yaw", "k_x", "k_y", "k_z", "b_x", "b_y", "b_z"]
WINDOWS = [5, 10, 25]


def bench(bin_dir, out, args):
    cmd = [os.path.join(bin_dir, "dvl_benchmark"), "--out", out, "--quiet"] + args
    print("seed_study:", " ".join(cmd[1:]), file=sys.stderr)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    rep = json.load(open(os.path.join(out, "report.json")))
    sweep_file = os.path.join(out, "sweep.json")
    return rep, (json.load(open(sweep_file)) if os.path.exists(sweep_file) else None)


def wrap(d):
    return (d + 180.0) % 360.0 - 180.0


def term_stats(etc, method):
    """Mean |error| and, over the repeats with a sigma, mean (error / sigma)^2 per term."""
    truth = etc["true_terms"]
    true_v = list(truth["euler_deg"]) + list(truth["k"]) + list(truth["b"])
    errs, z2 = [[] for _ in TERMS], [[] for _ in TERMS]
    for e in etc["methods"][method].get("estimates", []):  # hindsight has none
        if e.get("euler_deg") is None:
            continue
        est = list(e["euler_deg"]) + list(e["k"]) + list(e["b"])
        sig = list(e.get("euler_sigma_deg") or [None] * 3) + list(e.get("k_sigma") or [None] * 3) + \
            list(e.get("b_sigma") or [None] * 3)
        for t in range(9):
            err = wrap(est[t] - true_v[t]) if t < 3 else est[t] - true_v[t]
            errs[t].append(abs(err))
            if sig[t] is not None and sig[t] > 0:
                z2[t].append((err / sig[t]) ** 2)
    mean = lambda v: sum(v) / len(v) if v else None
    return [mean(v) for v in errs], [mean(v) for v in z2]


def row_stats(rep, method):
    """Per ETC VRMSE, the terms' mean |error| and mean z^2 averaged over the ETCs."""
    vr, errs, z2s = {}, [], []
    for etc in rep["etcs"]:
        if method not in etc["methods"]:
            continue
        vr[etc["name"]] = etc["methods"][method]["vrmse_mean"]
        e, z = term_stats(etc, method)
        errs.append(e)
        z2s.append(z)
    avg = lambda rows, t: (sum(r[t] for r in rows) / len(rows)) if rows and all(r[t] is not None for r in rows) else None
    vr["average"] = rep["average"][method]["vrmse_mean"]
    return {"vrmse": vr, "abs_err": [avg(errs, t) for t in range(9)], "mean_z2": [avg(z2s, t) for t in range(9)]}


def f4(v):
    return "-" if v is None else f"{v:.4f}"


def term_cell(v, t):
    if v is None:
        return "-"
    return f"{v:.2f}" if t < 3 else (f"{100 * v:.2f}" if t < 6 else f"{1000 * v:.2f}")


def sweep_table(sweep):
    """{method: {window_s: (vrmse, [roll, pitch, yaw] median sigma or None)}}."""
    out = {}
    for p in sweep:
        for m, a in p["average"].items():
            s = p["median_sigma"].get(m) or {}
            sig = None if s.get("yaw_deg") is None else [s["roll_deg"], s["pitch_deg"], s["yaw_deg"]]
            out.setdefault(m, {})[p["window_s"]] = (a["vrmse_mean"], sig)
    return out


def plot(sweeps, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fams = list(sweeps)
    fig, ax = plt.subplots(len(fams), 4, figsize=(16, 3.6 * len(fams)), squeeze=False)
    for i, fam in enumerate(fams):
        tab = sweep_table(sweeps[fam])
        for m in SWEEP_ROWS:
            if m not in tab:
                continue
            ws = sorted(tab[m])
            ax[i][0].plot(ws, [tab[m][w][0] for w in ws], "o-", label=m)
            for j, name in enumerate(["roll", "pitch", "yaw"]):
                pts = [(w, tab[m][w][1][j]) for w in ws if tab[m][w][1] is not None]
                if pts:
                    ax[i][j + 1].plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=m)
        ax[i][0].set_ylabel(f"{fam}\nVRMSE [m/s]")
        for j, name in enumerate(["roll", "pitch", "yaw"]):
            ax[i][j + 1].set_ylabel(f"median {name} sigma [deg]")
            ax[i][j + 1].set_yscale("log")
        for a in ax[i]:
            a.set_xlabel("calibration window [s]")
            a.set_xticks(WINDOWS)
            a.grid(alpha=0.3)
        ax[i][0].legend(fontsize=8)
    fig.suptitle("Window sweep: VRMSE and median 1-sigma against the calibration window "
                 "(seed_full states no sigma)")
    fig.tight_layout()
    fig.savefig(path + ".tmp.png", dpi=90)
    os.replace(path + ".tmp.png", path)


def markdown(public, dcnet, sweeps, command):
    rows = {m: row_stats(public, m) for m in ["baseline", "seed_baseline", "physics", "full", "seed_resalign",
                                             "seed_full", "oracle", "hindsight"]}
    rows["full + DCNet prior"] = row_stats(dcnet, "full")
    paper = public["seed_paper"]
    L = ["# The seed paper as published, beside the truthful pipeline", "",
         "Written by `" + command + "` (do not edit by hand). Public split: A-KIT calibration trajectory 7 "
         "(its first 25 s), evaluation 2, 8, 9, 10, `configs/etc_paper.toml`, 5 noise repeats, seed 1, "
         "`--sensor akit`. Rows (PROTOCOL section 4): `seed_baseline` the authors' SVD without the "
         "determinant guard; `seed_resalign` the seed's ResAlignNet alone and `seed_full` it then the seed's "
         "DCNet (models/pretrained/seed/, trained as the paper describes: README there); `physics` the window "
         "posterior; `full` it with ResAlignNet's roll counted once; `full + DCNet prior` with DCNet's terms "
         "too (`--dcnet-prior`); `oracle` the true ETC inverse (the floor of this data's correction model).", "",
         "## Table II: VRMSE [m/s] per ETC", "",
         "| | paper baseline | baseline | seed_baseline | paper ours | seed_full | full | oracle |",
         "|---|---|---|---|---|---|---|---|"]
    for e in ETCS + ["average"]:
        L.append(f"| {e} | {paper['baseline'][e]:.4f} | {f4(rows['baseline']['vrmse'].get(e))} | "
                 f"{f4(rows['seed_baseline']['vrmse'].get(e))} | {paper['full'][e]:.4f} | "
                 f"{f4(rows['seed_full']['vrmse'].get(e))} | {f4(rows['full']['vrmse'].get(e))} | "
                 f"{f4(rows['oracle']['vrmse'].get(e))} |")
    imp = lambda m: 100 * (1 - rows[m]["vrmse"]["average"] / rows["baseline"]["vrmse"]["average"])
    L += ["", f"Improvement over our baseline: seed_full {imp('seed_full'):.1f} %, full {imp('full'):.1f} % "
              f"(paper: {paper['improvement_pct_average']} % over its baseline).", "",
          "## Table III: the ablation, VRMSE [m/s] per ETC", "",
          "| | " + " | ".join(["paper ResAlignNet only", "paper full"] + ABLATION) + " |",
          "|---|" + "---|" * (len(ABLATION) + 2)]
    for e in ETCS + ["average"]:
        L.append(f"| {e} | {paper['resalign'][e]:.4f} | {paper['full'][e]:.4f} | " +
                 " | ".join(f4(rows[m]["vrmse"].get(e)) for m in ABLATION) + " |")
    L += ["", "## Terms: mean |error| and mean (error / sigma)^2, averaged over the ETCs", "",
          "Angles in deg, k in %, b in mm/s (seed_full's k and b are in the body axes, the truth in the "
          "DVL's: they differ by under 0.01 % and 0.01 mm/s at these angles). `-` for z^2: the row "
          "states no sigma (the seed rows, `oracle`); `-` for an error: the row fixes the term.", "",
          "| row | " + " | ".join(f"{t} err" for t in TERMS) + " | " + " | ".join(f"{t} z^2" for t in TERMS) + " |",
          "|---|" + "---|" * 18]
    for m in ABLATION:
        r = rows[m]
        fixed = lambda t: (m in ("seed_resalign",) and t >= 3) or (m == "baseline" and t >= 6)
        errs = ["-" if fixed(t) else term_cell(r["abs_err"][t], t) for t in range(9)]
        z2 = ["-" if (fixed(t) or r["mean_z2"][t] is None) else f"{r['mean_z2'][t]:.2f}" for t in range(9)]
        L.append(f"| {m} | " + " | ".join(errs) + " | " + " | ".join(z2) + " |")
    # What the measurements explain.
    sf, fu, orc = (rows[m]["vrmse"]["average"] for m in ("seed_full", "full", "oracle"))
    sr = rows["seed_resalign"]["vrmse"]["average"]
    k_err = rows["seed_full"]["abs_err"][3:6]
    L += ["", "## What differs from the paper, and why", "",
          f"- **The seed pipeline here: {sf:.4f} m/s against the paper's 0.1803** (ResAlignNet only: {sr:.4f} "
          f"against 0.1843). The oracle, which applies the true terms, gives {orc:.4f}: "
          + ("the seed pipeline is below the oracle, which no estimate of the terms can be; it is shrinking "
             "the lateral and vertical velocity, the data set's floor (a DVL/GT time offset and lever arm), "
             if sf < orc else
             "the seed pipeline is above the oracle: it does not beat the truth on this split; ")
          + f"its mean |k error| is {100 * k_err[0]:.2f} / {100 * k_err[1]:.2f} / {100 * k_err[2]:.2f} % "
          "against true terms of 0.1-0.5 %. The paper's 0.1803 is below our oracle as well: the measurement "
          "is consistent with the paper's DCNet having learnt the same floor, not the ETC's terms.",
          f"- **Baseline: {rows['baseline']['vrmse']['average']:.4f} against the paper's 0.5768.** The "
          f"unguarded SVD (seed_baseline) gives {rows['seed_baseline']['vrmse']['average']:.4f}: it does not "
          "explain the gap (docs/results/seed/seed_baseline.json: reflections on 26 of 250 windows, none on "
          "trajectory 7). Not explained by a measurement: the paper's calibration window start, its noise "
          "draws and its scalar scale factor's definition are not published.",
          f"- **The truthful rows.** `full` ({fu:.4f}) sits at {fu / orc:.3f} x the oracle; its sigmas are "
          "judged in the table above and in docs/results/families/. It does not reach the paper's figure "
          "because it estimates the ETC's terms and the floor is not one of them; `full+install` "
          "(docs/results/install_auto/) removes the floor.",
          "- **Training data.** The paper trains on one A-KIT trajectory; the seed models here on the public "
          "training split 1, 3, 4, 5, 6 (more data, same recording, evaluation ETCs excluded as the paper does).",
          ""]
    # The paper's baseline against ours at each window length, per ETC.
    ps = sweeps["public_split"]
    L += ["### The paper's baseline against ours at each window length", "",
          "Per ETC, VRMSE [m/s] of `baseline` (and `seed_baseline`) on the public split with a 5, 10 and 25 s "
          "calibration window (the sweep below), beside the paper's 25 s figures.", "",
          "| | paper (25 s) | " + " | ".join(f"baseline {p['window_s']:g} s" for p in ps) + " | " +
          " | ".join(f"seed_baseline {p['window_s']:g} s" for p in ps) + " |",
          "|---|---|" + "---|" * (2 * len(ps))]
    for e in ETCS + ["average"]:
        cell = lambda p, m: f4(p["average"][m]["vrmse_mean"] if e == "average" else p["vrmse_per_etc"][e][m])
        L.append(f"| {e} | {paper['baseline'][e]:.4f} | " + " | ".join(cell(p, "baseline") for p in ps) + " | " +
                 " | ".join(cell(p, "seed_baseline") for p in ps) + " |")
    closest = min(ps, key=lambda p: abs(p["average"]["baseline"]["vrmse_mean"] - paper["baseline"]["average"]))

    def pearson(p):
        x = [paper["baseline"][e] for e in ETCS]
        y = [p["vrmse_per_etc"][e]["baseline"] for e in ETCS]
        mx, my = sum(x) / len(x), sum(y) / len(y)
        sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
        sxx, syy = sum((a - mx) ** 2 for a in x), sum((b - my) ** 2 for b in y)
        return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")
    L += ["", f"Our baseline's average is closest to the paper's 0.5768 at {closest['window_s']:g} s "
              f"({closest['average']['baseline']['vrmse_mean']:.4f}). The correlation of the five ETCs' figures with "
              "the paper's is " + ", ".join(f"{pearson(p):+.2f} at {p['window_s']:g} s" for p in ps) +
          f"; the paper's spread over the ETCs ({min(paper['baseline'][e] for e in ETCS):.4f}-"
          f"{max(paper['baseline'][e] for e in ETCS):.4f}) is wider than ours at any length (" +
          ", ".join(f"{p['window_s']:g} s: {min(p['vrmse_per_etc'][e]['baseline'] for e in ETCS):.4f}-"
                    f"{max(p['vrmse_per_etc'][e]['baseline'] for e in ETCS):.4f}" for p in ps) +
          "). A shorter window alone does not explain the paper's baseline; its window start, noise draws and "
          "scalar scale factor are not published, and remain the unexplained part.", ""]
    # seed_full on vehicles it never saw.
    sims = {f: sweep_table(sw) for f, sw in sweeps.items() if f != "public_split"}
    L += ["- **seed_full on simulated vehicles it never saw** (25 s): " + "; ".join(
        f"{f} {t['seed_full'][25][0]:.4f} against physics {t['physics'][25][0]:.4f}" for f, t in sims.items()) +
        " m/s. Where a vehicle's floor is an installation like A-KIT's (a lever arm and a time offset: "
        "sim_vehicle_a) the learnt shrinkage can help; where it is not (sim_vehicle_b) it costs. It is a "
        "property of the recording, not an estimate of the DVL's terms, and it states no sigma.", ""]
    # The sweep.
    L += ["## Window sweep: VRMSE and median sigma against the window length", "",
          "Each length runs the networks trained for it (`models/pretrained/window_<W>s/`, "
          "`seed/window_<W>s/`; 25 s: the default ones). Plot: `seed/sweep.png`.", ""]
    targets = []
    for fam, sweep in sweeps.items():
        tab = sweep_table(sweep)
        L += [f"### {fam}", "", "| window [s] | " + " | ".join(f"{m} VRMSE" for m in SWEEP_ROWS) +
              " | full / physics | " + " | ".join(f"{m} sigma r/p/y [deg]" for m in ["baseline", "physics", "full"]) +
              " |", "|---|" + "---|" * (len(SWEEP_ROWS) + 4)]
        for w in WINDOWS:
            cells = [f4(tab.get(m, {}).get(w, (None,))[0]) for m in SWEEP_ROWS]
            ph, fl = tab.get("physics", {}).get(w), tab.get("full", {}).get(w)
            ratio = fl[0] / ph[0] if ph and fl else None
            targets.append({"family": fam, "window_s": w, "full_over_physics": ratio,
                            "met": ratio is not None and ratio <= 1.01})
            sig = []
            for m in ["baseline", "physics", "full"]:
                s = tab.get(m, {}).get(w, (None, None))[1]
                sig.append("-" if s is None else " / ".join(f"{x:.2f}" for x in s))
            L.append(f"| {w} | " + " | ".join(cells) + f" | {'-' if ratio is None else f'{ratio:.3f}'} | " +
                     " | ".join(sig) + " |")
        L.append("")
    met = sum(t["met"] for t in targets)
    ratio_text = lambda t: "no full" if t["full_over_physics"] is None else f"{t['full_over_physics']:.3f}"
    missed = [f"{t['family']} at {t['window_s']} s ({ratio_text(t)})" for t in targets if not t["met"]]
    L += [f"Target `full` <= 1.01 x `physics` at 5, 10 and 25 s: met in {met} of {len(targets)} cases"
          + ("." if not missed else "; not met: " + ", ".join(missed) + "."), ""]
    return "\n".join(L), {"rows": rows, "targets": targets}


def write_atomic(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "bin"))
    ap.add_argument("--data", default=os.environ.get("DVLINIT_AKIT_DIR", os.path.join(ROOT, "..", "shared", "data", "akit")))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "results"), help="writes OUT/seed.md and OUT/seed/")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    command = "scripts/seed_study.py" + "".join(" " + x for x in sys.argv[1:])
    dst = os.path.join(a.out, "seed")
    os.makedirs(dst, exist_ok=True)
    common = ["--repeats", str(a.repeats), "--seed", "1"]
    sweep = ["--sweep-window-s", ",".join(str(w) for w in WINDOWS)]
    with tempfile.TemporaryDirectory() as work:
        public, public_sweep = bench(a.bin_dir, os.path.join(work, "public"), [
            "--data", a.data, "--sensor", "akit", "--methods",
            "baseline,seed_baseline,physics,full,seed_resalign,seed_full,oracle,hindsight"] + common + sweep)
        dcnet, _ = bench(a.bin_dir, os.path.join(work, "public_dcnet"), [
            "--data", a.data, "--sensor", "akit", "--methods", "full", "--dcnet-prior"] + common)
        fam = os.path.join(work, "families")
        subprocess.run([os.path.join(HERE, "families.sh"), fam], check=True,
                       env=dict(os.environ, FAMILIES_DATA_ONLY="1",
                                BUILD_DIR=os.path.dirname(os.path.abspath(a.bin_dir))))
        sweeps = {"public_split": public_sweep}
        for v in ("sim_vehicle_a", "sim_vehicle_b"):
            _, sweeps[v] = bench(a.bin_dir, os.path.join(work, v), [
                "--data", os.path.join(fam, "data", v), "--calib", "1", "--eval", "2,3,4,5",
                "--methods", ",".join(SWEEP_ROWS)] + common + sweep)
            os.makedirs(os.path.join(dst, v), exist_ok=True)
            shutil.copy(os.path.join(work, v, "sweep.json"), os.path.join(dst, v, "sweep.json"))
        for name in ("public", "public_dcnet"):
            os.makedirs(os.path.join(dst, name), exist_ok=True)
            for f in ("report.json", "report.md", "sweep.json"):
                if os.path.exists(os.path.join(work, name, f)):
                    shutil.copy(os.path.join(work, name, f), os.path.join(dst, name, f))
    md, summary = markdown(public, dcnet, sweeps, command)
    summary["command"] = command
    write_atomic(os.path.join(dst, "summary.json"), json.dumps(summary, indent=1) + "\n")
    plot(sweeps, os.path.join(dst, "sweep.png"))
    write_atomic(os.path.join(a.out, "seed.md"), md + "\n")
    print(md)


if __name__ == "__main__":
    main()
