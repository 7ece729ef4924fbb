"""What the Python tests that CTest runs share: a failure (exit 1) and a skip (exit 77, CTest's
Skipped), which under CI=true is a failure, since there scripts/setup.sh has installed what the
test needs."""
import os
import sys

SKIP = 77


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def skip(msg):
    if os.environ.get("CI") in ("true", "1"):
        fail(msg + " (CI: scripts/setup.sh installs it)")
    print("SKIP: " + msg)
    sys.exit(SKIP)
