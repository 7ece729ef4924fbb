#!/usr/bin/python3
"""How long dvlinit takes to build (issue 37; docs/PERFORMANCE.md, "Build").

Into a scratch folder, with an empty compiler cache of its own (CCACHE_DIR in the scratch folder,
so no hit comes from an earlier build):

  release:  a clean configure and Release build (no cache hits), a no-op rebuild, then the build
            folder removed and built again on the now warm cache;
  sanitize: the sanitizer stage of scripts/test.sh (its build, then its tests), as the checkout
            builds it: scripts/sanitize_build.sh where it exists, else the commands of the
            scripts/test.sh of its time.

Each figure is a wall time on this machine (`nproc` jobs). With Ninja, the ten slowest translation
units come from its log (.ninja_log: each compile's own wall time, two side by side on 2 cores).
Measure two checkouts side by side, one after the other on a quiet machine:

  git worktree add /tmp/before <commit>
  /usr/bin/python3 scripts/build_times.py --source /tmp/before --label before --out B.json
  /usr/bin/python3 scripts/build_times.py --label after --out A.json

Writes OUT (JSON, through scripts/write_json.py) and prints a summary. Needs the packages of
scripts/setup.sh; changes nothing in the checkout."""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from write_json import write_json  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def run(cmd, env, cwd=None, quiet=True):
    """Runs cmd and returns its wall time [s]; a failure stops the measurement with its output."""
    t0 = time.monotonic()
    p = subprocess.run(cmd, env=env, cwd=cwd, text=True,
                       stdout=subprocess.PIPE if quiet else None,
                       stderr=subprocess.STDOUT if quiet else None)
    dt = time.monotonic() - t0
    if p.returncode != 0:
        if quiet:
            sys.stderr.write(p.stdout[-20000:])
        raise SystemExit(f"build_times: {' '.join(map(str, cmd))} failed (exit {p.returncode})")
    return dt


def ninja_units(build):
    """(seconds, output) of every compiled object in a Ninja build's log, slowest first."""
    log = build / ".ninja_log"
    if not log.is_file():
        return []
    units = {}
    for line in log.read_text().splitlines():
        if line.startswith("#"):
            continue
        start, end, _, out, _ = line.split("\t")
        if out.endswith(".o") or out.endswith(".gch"):
            units[out] = (int(end) - int(start)) / 1000.0  # the last entry of a file counts
    return sorted(((s, o) for o, s in units.items()), reverse=True)


def unit_summary(units):
    return {"objects": len(units), "seconds_total": round(sum(s for s, _ in units), 1),
            "slowest": [{"object": o, "s": round(s, 1)} for s, o in units[:10]]}


def cmake_generator(args):
    if args.generator:
        return args.generator
    return "Ninja" if shutil.which("ninja") else "Unix Makefiles"


def ccache_stats(env):
    if not shutil.which("ccache"):
        return None
    p = subprocess.run(["ccache", "--print-stats"], env=env, text=True, capture_output=True)
    stats = dict(line.split("\t", 1) for line in p.stdout.splitlines() if "\t" in line)
    keys = ("direct_cache_hit", "preprocessed_cache_hit", "cache_miss")
    return {k: int(stats[k]) for k in keys if k in stats}


def release(args, src, scratch, env):
    build = scratch / "build"
    gen = cmake_generator(args)
    configure = ["cmake", "-S", src, "-B", build, "-G", gen, "-DCMAKE_BUILD_TYPE=Release"]
    jobs = ["-j", str(args.jobs)]
    out = {"stage": "release", "generator": gen}
    out["configure_s"] = round(run(configure, env), 1)
    print("build_times: clean build ...", flush=True)
    out["clean_build_s"] = round(run(["cmake", "--build", build] + jobs, env), 1)
    out["units"] = unit_summary(ninja_units(build))
    out["noop_rebuild_s"] = round(run(["cmake", "--build", build] + jobs, env), 1)
    cache = build / "CMakeCache.txt"
    uses_ccache = "DVLINIT_CCACHE_PROGRAM:FILEPATH=/" in cache.read_text()
    out["ccache"] = uses_ccache
    if uses_ccache:
        out["ccache_after_clean"] = ccache_stats(env)
        subprocess.run(["ccache", "--zero-stats"], env=env, capture_output=True)
        shutil.rmtree(build)
        run(configure, env)
        print("build_times: clean build again, warm cache ...", flush=True)
        out["warm_ccache_build_s"] = round(run(["cmake", "--build", build] + jobs, env), 1)
        out["ccache_warm"] = ccache_stats(env)
    return out


def sanitize(args, src, scratch, env):
    build = scratch / "build-sanitize"
    out = {"stage": "sanitize"}
    script = src / "scripts" / "sanitize_build.sh"
    t0 = time.monotonic()
    if script.is_file():
        out["commands"] = f"scripts/sanitize_build.sh {build}"
        run(["bash", script, build], env)
    else:  # scripts/test.sh before issue 37
        out["commands"] = "cmake -DDVLINIT_WITH_TORCH=OFF -DDVLINIT_SANITIZE=ON RelWithDebInfo; all"
        run(["cmake", "-S", src, "-B", build, "-DDVLINIT_WITH_TORCH=OFF", "-DDVLINIT_SANITIZE=ON",
             "-DCMAKE_BUILD_TYPE=RelWithDebInfo"], env)
        run(["cmake", "--build", build, "-j", str(args.jobs)], env)
    out["build_s"] = round(time.monotonic() - t0, 1)
    out["units"] = unit_summary(ninja_units(build))
    print("build_times: the stage's tests ...", flush=True)
    out["tests_s"] = round(run(["ctest", "-j", str(args.jobs), "-E", "consumer_find_package",
                                "--output-on-failure"], env, cwd=build), 1)
    out["stage_s"] = round(out["build_s"] + out["tests_s"], 1)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", default=str(ROOT), help="checkout to build (default: this one)")
    ap.add_argument("--label", required=True, help="name of this measurement in OUT")
    ap.add_argument("--stage", choices=("release", "sanitize"), default="release")
    ap.add_argument("--generator", help="CMake generator (default: Ninja where installed)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", required=True, help="JSON file to write")
    args = ap.parse_args()
    src = Path(args.source).resolve()
    if not (src / "CMakeLists.txt").is_file():
        raise SystemExit(f"build_times: {src}: no CMakeLists.txt (expected a dvlinit checkout)")
    scratch = Path(tempfile.mkdtemp(prefix="dvlinit-build-times-"))
    env = dict(os.environ, CCACHE_DIR=str(scratch / "ccache"))
    commit = subprocess.run(["git", "-C", src, "rev-parse", "--short", "HEAD"], text=True,
                            capture_output=True).stdout.strip()
    try:
        result = (release if args.stage == "release" else sanitize)(args, src, scratch, env)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result = {"label": args.label, "commit": commit, "jobs": args.jobs,
              "machine": f"{os.cpu_count()} cores", "date": time.strftime("%Y-%m-%d %H:%M"),
              **result}
    write_json(args.out, result)
    for k, v in result.items():
        if k != "units":
            print(f"  {k}: {v}")
    for u in result.get("units", {}).get("slowest", []):
        print(f"  {u['s']:6.1f} s  {u['object']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
