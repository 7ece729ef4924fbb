#!/usr/bin/env python3
"""Checks that includes point down only (docs/ARCHITECTURE.md): every `#include "dvlinit/<room>/..."`
in a room's sources and headers must name a room that room may use. Exits 1 listing each include
that points up or sideways.

  python3 scripts/check_layers.py          # check (scripts/test.sh runs it)
  python3 scripts/check_layers.py --print  # the table of what each room may include

The streams half of logs/ (frames.hpp, streams.hpp, vehicle_log.hpp: data, no file) is a room of
its own: the estimator may take streams, but it never includes a reader of a log format."""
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
    if bad:
        print(f"check_layers: {len(bad)} includes point up or sideways (docs/ARCHITECTURE.md):",
              file=sys.stderr)
        for b in bad:
            print("  " + b, file=sys.stderr)
        return 1
    print("check_layers: every include points down")
    return 0


if __name__ == "__main__":
    sys.exit(main())
