#!/usr/bin/env python3
"""Checks that includes point down only (docs/ARCHITECTURE.md): every `#include "dvlinit/<room>/..."`
in a room's sources and headers must name a room that room may use. Exits 1 listing each include
that points up or sideways.

  python3 scripts/check_layers.py          # check (scripts/test.sh runs it)
  python3 scripts/check_layers.py --print  # the table of what each room may include

The streams half of logs/ (frames.hpp, streams.hpp, vehicle_log.hpp: data, no file) is a room of
its own: the estimator may take streams, but it never includes a reader of a log format.

It also audits LibTorch (issue 37): a source file (.cpp anywhere in the tree: libraries, tools,
tests, benchmarks) whose includes reach a LibTorch header (<torch/...>, <ATen/...>, <c10/...>),
directly or through headers of the project, must itself use LibTorch (torch::, at::, c10::,
TORCH_...), and a tool's main (infer/, train/*.cpp) or the Python module may not reach one at
all. Such headers cost 15-30 s per translation unit on 2 cores; a tool that wants a
network goes through the torch-free pipeline/neural.hpp."""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
STREAMS = {"logs/frames.hpp", "logs/streams.hpp", "logs/vehicle_log.hpp"}
# room -> rooms it may include (itself always). "streams" is the data half of logs/.
ALLOWED = {
    "core": set(),
    "streams": {"core"},
    "logs": {"core", "streams"},
    "noise": {"core"},
    "models": {"core"},
    "pipeline": {"core", "streams", "noise", "models"},
    "eval": {"core", "streams", "noise", "pipeline"},
    "app": {"core", "noise", "streams", "logs"},
    "train": {"core", "streams", "logs", "noise", "models", "pipeline", "app"},
    # The Python module: a front end like the tools, without their CLI frame (app).
    "python": {"core", "streams", "logs", "noise", "models", "pipeline"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"dvlinit/([a-z_]+)/([^"]+)"', re.M)


def room_of_header(folder, name):
    """The room of an included header: logs/ splits into streams and logs."""
    if folder == "logs" and f"logs/{name}" in STREAMS:
        return "streams"
    return folder


def room_of_file(path):
    rel = path.relative_to(ROOT).as_posix()
    top = rel.split("/", 1)[0]
    if top == "logs":
        name = rel.rsplit("/", 1)[-1]
        stem = name.rsplit(".", 1)[0]
        if f"logs/{stem}.hpp" in STREAMS:
            return "streams"
    return top


TORCH_INCLUDE = re.compile(r'^\s*#\s*include\s*<(torch|ATen|c10|caffe2)/', re.M)
ANY_INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)
USES_TORCH = re.compile(r'\b(torch|at|c10|c10d)::|\bTORCH_[A-Z_]+')
SKIP_DIRS = {"node_modules", ".git"}


def resolve(include, including):
    """The project file a quoted include names: beside the including file, else under a room's
    include/ folder; None for a file outside the project."""
    beside = including.parent / include
    if beside.is_file():
        return beside
    if include.startswith("dvlinit/"):
        room = include.split("/")[1]
        for candidate in (ROOT / room / "include" / include,
                          ROOT / "logs" / room / "include" / include):
            if candidate.is_file():
                return candidate
    return None


def reaches_torch(path, memo, stack=()):
    """The chain of project files through which path includes a LibTorch header, or None."""
    if path in memo:
        return memo[path]
    memo[path] = None  # a cycle reaches nothing new
    text = path.read_text(encoding="utf-8", errors="replace")
    if TORCH_INCLUDE.search(text):
        memo[path] = [path]
        return memo[path]
    for m in ANY_INCLUDE.finditer(text):
        target = resolve(m.group(1), path)
        if target is not None:
            chain = reaches_torch(target, memo)
            if chain:
                memo[path] = [path] + chain
                return memo[path]
    return None


def is_front_end(rel):
    """A tool's main or the Python module: they reach LibTorch only through the libraries."""
    parts = rel.parts
    return (parts[0] in ("infer", "python") or
            (parts[0] == "train" and len(parts) == 2))


def torch_audit():
    """Source files that include LibTorch (directly or not) without using it."""
    memo, bad = {}, []
    for path in sorted(ROOT.rglob("*.cpp")):
        rel = path.relative_to(ROOT)
        if SKIP_DIRS & set(rel.parts) or rel.parts[0].startswith("build"):
            continue
        chain = reaches_torch(path, memo)
        if not chain:
            continue
        via = " -> ".join(p.relative_to(ROOT).as_posix() for p in chain)
        if is_front_end(rel):
            bad.append(f"{rel.as_posix()}: a tool includes LibTorch ({via}); its networks and "
                       "threads go through dvlinit/pipeline/neural.hpp")
        elif not USES_TORCH.search(path.read_text(encoding="utf-8", errors="replace")):
            bad.append(f"{rel.as_posix()}: includes LibTorch ({via}) but uses none of it")
    return bad


def main():
    if "--print" in sys.argv:
        for room, allowed in ALLOWED.items():
            print(f"{room:9s} may include: {', '.join(sorted(allowed | {room}))}")
        return 0
    bad = []
    for folder in ALLOWED:
        if folder == "streams":
            continue
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix not in (".hpp", ".cpp", ".h") or not path.is_file():
                continue
            room = room_of_file(path)
            # Tools inside a room's folder (train/*.cpp at its top) are tools, not the library.
            rel = path.relative_to(ROOT).as_posix()
            if room == "train" and rel.count("/") == 1:
                continue
            text = path.read_text(encoding="utf-8", errors="replace")
            for m in INCLUDE.finditer(text):
                target = room_of_header(m.group(1), m.group(2))
                if target != room and target not in ALLOWED.get(room, set()):
                    line = text.count("\n", 0, m.start()) + 1
                    bad.append(f"{rel}:{line}: {room} includes dvlinit/{m.group(1)}/{m.group(2)} "
                               f"({target}); {room} may include only "
                               f"{', '.join(sorted(ALLOWED[room] | {room}))}")
    torch_bad = torch_audit()
    if bad:
        print(f"check_layers: {len(bad)} includes point up or sideways (docs/ARCHITECTURE.md):",
              file=sys.stderr)
        for b in bad:
            print("  " + b, file=sys.stderr)
    if torch_bad:
        print(f"check_layers: {len(torch_bad)} sources include LibTorch without using it:",
              file=sys.stderr)
        for b in torch_bad:
            print("  " + b, file=sys.stderr)
    if bad or torch_bad:
        return 1
    print("check_layers: every include points down; LibTorch only where it is used")
    return 0


if __name__ == "__main__":
    sys.exit(main())
