#!/usr/bin/env python3
"""Classifies the findings of a fuzz_pack run: where each happened and what it was.

  /usr/bin/python3 tests/fuzz/classify_pack_findings.py ARTIFACTS_DIR [--bin build-fuzz/bin/fuzz_pack]
        [--replay build/bin/fuzz_pack_replay] [--json FILE]

A finding of fuzz_pack can come from the sandbox's child: it is a fork of the fuzzer, so a
sanitizer report there runs libFuzzer's death callback and leaves a crash file although the tool's
process went on to report a clear error. Each file is therefore replayed:
  - with the fuzzer's ASan build (--bin) on that one input: the exit status says whether the
    tool's own process survived (0: the report was the child's, "contained"), and the first frame
    of the ASan report names the libhdf5 function;
  - with the Release replay (--replay, DVLINIT_FUZZ_VERBOSE=1): what a user's tool says of it
    (a clear error, or accepted), and whether that process crashed.
It also notes whether the input carries dvl_pack's digest. Prints a table; --json writes the
counts and the per-function tally. Standard library only."""
import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

MAGIC = b"dvlinit-pack-digest\n"
FRAME = re.compile(r"#\d+ 0x[0-9a-f]+ in (\S+)")
SIGNAL = re.compile(r"crashed reading it in the sandbox \(signal \d+, (SIG[A-Z]+)\)")


def first_frame(report: str) -> str:
    """The first frame of the first sanitizer report that is not the sanitizer's own."""
    start = report.find("ERROR: AddressSanitizer")
    if start < 0:
        start = report.find("runtime error:")
    if start < 0:
        return ""
    for m in FRAME.finditer(report, start):
        name = m.group(1)
        if not name.startswith(("__asan", "__interceptor", "__sanitizer", "memcpy", "__memcpy")):
            return name
    return ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("artifacts", type=Path)
    ap.add_argument("--bin", type=Path, default=Path("build-fuzz/bin/fuzz_pack"))
    ap.add_argument("--replay", type=Path, default=Path("build/bin/fuzz_pack_replay"))
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    files = sorted(p for p in a.artifacts.iterdir()
                   if p.is_file() and p.name.split("-")[0] in ("crash", "leak", "timeout", "oom"))
    if not files:
        print(f"classify: no findings in {a.artifacts}")
    asan_env = dict(os.environ, ASAN_OPTIONS="allocator_may_return_null=1:detect_leaks=0",
                    DVLINIT_FUZZ_VERBOSE="1")
    rel_env = dict(os.environ, DVLINIT_FUZZ_VERBOSE="1")
    tally = collections.Counter()
    functions = collections.Counter()
    rows = []
    for f in files:
        digest = f.read_bytes().startswith(MAGIC)
        with tempfile.TemporaryDirectory() as scratch:  # the child's crash file lands here
            r = subprocess.run([str(a.bin.resolve()), str(f.resolve())], env=asan_env, cwd=scratch,
                               capture_output=True, text=True, errors="replace", timeout=900)
        where = "contained in the child" if r.returncode == 0 else "the tool's process"
        signal = SIGNAL.search(r.stderr)
        fn = first_frame(r.stderr) or (f"the child killed by {signal.group(1)}, no sanitizer report"
                                       if signal else "(no sanitizer report)")
        q = subprocess.run([str(a.replay), str(f)], env=rel_env, capture_output=True, text=True,
                           errors="replace", timeout=900)
        errors = [line for line in q.stderr.splitlines() if line.startswith("  error: ")]
        release = ("crash" if q.returncode != 0 else "clear error" if errors else "accepted")
        tally[(where, release, digest)] += 1
        functions[fn] += 1
        rows.append({"file": f.name, "digest": digest, "asan": where, "asan_function": fn,
                     "release": release, "release_error": errors[0][9:] if errors else ""})
    print(f"{len(files)} findings in {a.artifacts}")
    print("| with digest | under ASan | Release tool | inputs |\n|---|---|---|---|")
    for (where, release, digest), n in sorted(tally.items()):
        print(f"| {'yes' if digest else 'no'} | {where} | {release} | {n} |")
    print("\nfirst frame of the ASan report:")
    for fn, n in functions.most_common():
        print(f"  {n:4d} {fn}")
    if a.json:
        out = {
            "command": "tests/fuzz/classify_pack_findings.py " + str(a.artifacts),
            "inputs": len(files),
            "with_digest": sum(r["digest"] for r in rows),
            "asan_contained_in_child": sum(r["asan"] == "contained in the child" for r in rows),
            "asan_in_tool_process": sum(r["asan"] == "the tool's process" for r in rows),
            "release_clear_error": sum(r["release"] == "clear error" for r in rows),
            "release_accepted": sum(r["release"] == "accepted" for r in rows),
            "release_crash": sum(r["release"] == "crash" for r in rows),
            "asan_first_frame": dict(functions.most_common()),
        }
        tmp = a.json.with_suffix(a.json.suffix + ".tmp")
        tmp.write_text(json.dumps(out, indent=1) + "\n")
        tmp.replace(a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
