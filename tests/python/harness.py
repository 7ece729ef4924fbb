"""What the Python tests that CTest runs share: a failure (exit 1) and a skip (exit 77, CTest's
Skipped), which under CI=true is a failure, since there scripts/setup.sh has installed what the
test needs; and a command run with its failure reported so."""
import os
import shutil
import subprocess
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


def run(cmd, cwd, expect_ok=True):
    """Runs a command in cwd; a non-zero exit fails the test with its output's tail, unless
    expect_ok is false (the caller judges the refusal)."""
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if expect_ok and r.returncode != 0:
        fail(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}")
    return r


def need_node(source_dir):
    """tests/node (Foxglove's MCAP and CDR libraries, scripts/setup.sh's npm ci) and node, or a
    skip; the folder."""
    node_dir = os.path.join(source_dir, "tests", "node")
    if not os.path.isdir(os.path.join(node_dir, "node_modules")) or shutil.which("node") is None:
        skip("Foxglove's libraries (tests/node/node_modules) or node are missing")
    return node_dir


def need_modules(*modules):
    """Debian's /usr/bin/python3 importing every module (rosbag, h5py, ...), or a skip."""
    code = "; ".join("import " + m for m in modules)
    if subprocess.run(["/usr/bin/python3", "-c", code], capture_output=True).returncode:
        skip("/usr/bin/python3 cannot import " + ", ".join(modules))
