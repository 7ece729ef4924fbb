#!/usr/bin/env python3
"""Writes the JSON text on standard input to OUT, indented, through a temporary file renamed into
place: a text that is not JSON is an error naming where it breaks, and OUT stays as it was.
For the shell scripts that assemble a result file (scripts/fuzz_campaign.sh,
tests/reliability/inject_faults.sh); Python scripts import write_json(OUT, DATA).

  ... | /usr/bin/python3 scripts/write_json.py OUT      exit 0 written, 1 invalid JSON, 2 usage
Standard library only."""
import json
import os
import sys
from pathlib import Path


def write_json(out, data) -> None:
    """Writes DATA to OUT as indented JSON through a temporary file renamed into place."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.tmp.{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, out)


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: ... | write_json.py OUT", file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    text = sys.stdin.read()
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        print(f"write_json: {out}: the text is not JSON ({e}); nothing written", file=sys.stderr)
        return 1
    write_json(out, data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
