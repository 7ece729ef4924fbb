#!/usr/bin/env python3
"""Lists the CTests of one ctest run that did not run (Skipped: exit 77, SKIP_RETURN_CODE; or
Not Run, Disabled) and, under CI (CI=true or CI=1), fails for each one that is not on the
reviewed allow list tests/allowed_skips.txt (issue 29: a test that CI is meant to run must not
silently skip). Outside CI it only prints them.

  ctest --output-junit /tmp/ctest.xml ...          # then:
  python3 scripts/check_skips.py --stage main /tmp/ctest.xml
  python3 scripts/check_skips.py --self-test       # its own check on tests/skips/*.xml

It reads CTest's JUnit file (ctest --output-junit, CTest >= 3.21): a <testcase> with a
<skipped> child did not run, its message is CTest's reason (SKIP_RETURN_CODE=77). The allow
list has one test name a line, then '#' and the reason; a line without a reason is an error.
scripts/test.sh runs this after each ctest (the main stage and the sanitizer stage).

Exit status: 0 when nothing failed the check, 1 when under CI a test skipped that the list does
not allow, 2 for a usage error or an unreadable JUnit file or allow list. Standard library only.
"""
from __future__ import annotations

import argparse
import io
import os
import pathlib
import sys
import tempfile
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parent.parent
ALLOW = ROOT / "tests" / "allowed_skips.txt"
FIXTURES = ROOT / "tests" / "skips"


class Bad(Exception):
    """An input this check cannot read: exit 2."""


def in_ci() -> bool:
    return os.environ.get("CI") in ("true", "1")


def read_allow(path: pathlib.Path) -> dict[str, str]:
    """Test name -> reason, from the allow list."""
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise Bad(f"{path}: cannot read the allow list: {e.strerror}") from e
    allowed: dict[str, str] = {}
    for n, line in enumerate(lines, 1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        name, _, reason = (part.strip() for part in text.partition("#"))
        if not name or len(name.split()) != 1:
            raise Bad(f"{path}:{n}: expected one test name before '#', got '{name}'")
        if not reason:
            raise Bad(f"{path}:{n}: {name}: expected the reason it may skip after '#'")
        if name in allowed:
            raise Bad(f"{path}:{n}: {name} is listed twice")
        allowed[name] = reason
    return allowed


def skip_line(output: str) -> str:
    """The test's own reason: the first line of its output that says SKIP (DVLINIT_SKIP's
    "SKIPPED: ...", harness.py's and run_cases.py's "SKIP ..."), else nothing."""
    for line in output.splitlines():
        if "SKIP" in line:
            return "; " + line.strip()[:300]
    return ""


def read_skips(path: pathlib.Path) -> tuple[int, list[tuple[str, str]]]:
    """(number of tests, [(name, CTest's reason)] of those that did not run) of a JUnit file."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise Bad(f"{path}: expected CTest's JUnit file (ctest --output-junit): {e}") from e
    cases = list(root.iter("testcase"))
    if root.tag not in ("testsuite", "testsuites"):
        raise Bad(f"{path}: expected a <testsuite> (ctest --output-junit), found <{root.tag}>")
    skips = []
    for case in cases:
        name = case.get("name")
        if not name:
            raise Bad(f"{path}: a <testcase> without a name")
        skipped = case.find("skipped")
        if skipped is not None or case.get("status") in ("notrun", "disabled"):
            why = skipped.get("message", "") if skipped is not None else case.get("status", "")
            skips.append((name, (why or "did not run") + skip_line(case.findtext("system-out") or "")))
    return len(cases), skips


def check(junit: pathlib.Path, allow: pathlib.Path, stage: str, ci: bool, out=sys.stdout) -> int:
    """Prints the skips of one run; 1 when under CI one is not allowed, else 0."""
    allowed = read_allow(allow)
    total, skips = read_skips(junit)
    where = f"check_skips[{stage}]"
    if not skips:
        print(f"{where}: none of the {total} tests skipped", file=out)
        return 0
    bad = [(n, why) for n, why in skips if n not in allowed]
    print(f"{where}: {len(skips)} of {total} tests did not run:", file=out)
    for name, why in skips:
        note = f"allowed: {allowed[name]}" if name in allowed else "NOT on the allow list"
        print(f"  {name} ({why}): {note}", file=out)
    if not bad:
        return 0
    if not ci:
        print(f"{where}: outside CI only listed; under CI=true the {len(bad)} not allowed would fail", file=out)
        return 0
    for name, _ in bad:
        print(f"{where}: FAIL: {name} skipped under CI={os.environ.get('CI', 'true')}; CI must run it "
              f"(its reason is above), or, if it is genuinely out of CI's scope, "
              f"list it with the reason in {allow}", file=out)
    return 1


def self_test() -> int:
    """The check on the fixtures of tests/skips/: the outcome each should give."""
    allow = FIXTURES / "allowed_skips.txt"
    cases = [  # (JUnit fixture, CI, expected exit, a line the output must have)
        ("skipped_not_allowed.xml", True, 1, "FAIL: test_io_akit skipped under CI"),
        ("skipped_not_allowed.xml", False, 0, "test_io_akit (SKIP_RETURN_CODE=77; SKIPPED: DVLINIT_AKIT_DIR is not set"),
        ("skipped_allowed.xml", True, 0, "): allowed: mount: a fixture reason"),
        ("none_skipped.xml", True, 0, "none of the 2 tests skipped"),
    ]
    failed = 0
    for fixture, ci, want_rc, want_line in cases:
        out = io.StringIO()
        try:
            rc = check(FIXTURES / fixture, allow, "self-test", ci, out=out)
        except Bad as e:
            rc, out = 2, io.StringIO(str(e))
        text = out.getvalue()
        ok = rc == want_rc and want_line in text
        failed += not ok
        print(f"check_skips self-test: {fixture} CI={ci}: exit {rc} (want {want_rc}): {'ok' if ok else 'FAIL'}")
        if not ok:
            print(text, end="")
    for text, want in (("bad_input\n", "expected the reason"), ("a b # x\n", "one test name"),
                       ("t # x\nt # y\n", "listed twice")):
        with tempfile.TemporaryDirectory() as tmp:
            bad = pathlib.Path(tmp) / "allowed_skips.txt"
            bad.write_text(text)
            try:
                read_allow(bad)
                msg = "accepted"
            except Bad as e:
                msg = str(e).replace(str(bad), "allowed_skips.txt")
        ok = want in msg
        failed += not ok
        print(f"check_skips self-test: allow list {text.strip()!r}: {msg}: {'ok' if ok else 'FAIL'}")
    return 1 if failed else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    ap.add_argument("junit", nargs="?", type=pathlib.Path, help="CTest's JUnit file (ctest --output-junit FILE)")
    ap.add_argument("--allow", type=pathlib.Path, default=ALLOW, help=f"the allow list (default: {ALLOW})")
    ap.add_argument("--stage", default="ctest", help="name of the run in the messages (main, sanitize)")
    ap.add_argument("--ci", choices=("auto", "yes", "no"), default="auto",
                    help="treat the run as CI (default auto: CI=true or CI=1 in the environment)")
    ap.add_argument("--self-test", action="store_true", help="check this script on tests/skips/*.xml")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    if a.junit is None:
        ap.error("expected a JUnit file (or --self-test)")
    ci = in_ci() if a.ci == "auto" else a.ci == "yes"
    try:
        return check(a.junit, a.allow, a.stage, ci)
    except Bad as e:
        print(f"check_skips: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
