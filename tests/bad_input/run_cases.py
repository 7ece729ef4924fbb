#!/usr/bin/python3
"""The table of bad inputs: every case runs a real tool on one bad
input and asserts a non-zero exit, an error message that names the file and
the line, column, field or key and what was expected, and that nothing in the
case folder was created, changed or removed (no output, no temp file).

The cases live in cases.toml next to this file (one home); this driver builds
small good inputs once (simulated logs, a tiny pack, the pretrained models, a
short copy of an A-KIT trajectory), and for each case copies what it uses into
a fresh folder, applies the case's mutations, snapshots the folder (hashes),
runs the tool there and compares.

    /usr/bin/python3 tests/bad_input/run_cases.py --bin-dir build/bin \
        [--source-dir .] [--akit-dir ../shared/data/akit] [--markdown FILE] [--json FILE] [--only REGEX] [-j 2]

Python 3.11 standard library only; h5py for the HDF5 mutations (those cases
are skipped when it is missing). Cases that need the A-KIT data skip without
it; the full-disk cases (a small tmpfs) skip when mount is not permitted, and
so do the read-only ones for root (a user who is not root gets file modes
instead). A skip is printed as SKIP, never counted as a pass. Exit status: 0
when every case passed, 77 (CTest's SKIP_RETURN_CODE) when none failed but some
skipped, 1 when one failed or, under CI=true, when cases skipped for want of
the A-KIT data, a package scripts/setup.sh installs or a tool of the build; 2 when the case table
itself is bad.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
import zipfile
from pathlib import Path

SKIP_RETURN_CODE = 77

HERE = Path(__file__).resolve().parent
TIMEOUT_S = 120


# Bags with one defect each, from log.bag: no messages; the DVL topic of another type; DVL stamps
# going backwards at message 6; odometry only over the first 10 s.
BAD_BAGS = """
import rosbag
import rospy
rosbag.Bag("empty.bag", "w").close()
def src():
    return list(rosbag.Bag("log.bag").read_messages())
with rosbag.Bag("wrong.bag", "w") as b:
    for topic, m, t in src():
        if topic == "/nav/odom":
            b.write(topic, m, t)
            b.write("/dvl/twist", m, t)
with rosbag.Bag("backwards.bag", "w") as b:
    n = 0
    for topic, m, t in src():
        if topic == "/dvl/twist":
            n += 1
            if n == 6:
                m.header.stamp = m.header.stamp - rospy.Duration(3.0)
        b.write(topic, m, t)
with rosbag.Bag("shortref.bag", "w") as b:
    t0 = None
    for topic, m, t in src():
        t0 = t0 or m.header.stamp.to_sec()
        if topic == "/nav/odom" and m.header.stamp.to_sec() - t0 > 10:
            continue
        b.write(topic, m, t)
"""

# Good inputs written by the driver itself: the cases name their line numbers.
SENSOR_TOML = """\
name = "test"
[mounting]
nominal_euler_deg = [0, 0, 0]
misalignment_range_deg = [7, 7, 7]
[terms]
scale_range_pct = [1, 1, 1]
bias_beam_range_mps = 0.001
[noise]
beam_std_mps = [0.0001, 0.005]
reference_std_mps = [0.001, 0.01]
white = false
[systematic]
rotation_mean_deg = [0, 0, 0.6]
rotation_sd_deg = [0, 0.1, 0.8]
scale_mean_pct = [0, 0, 0]
scale_sd_pct = [0.4, 0, 0]
source = "test"
[floor]
velocity_sd_mps = [0, 0, 0]
"""

ETCS_TOML = """\
# Two ETCs of the seed's Table I (PROTOCOL section 3).
[[etc]]
name = "ETC1"
euler_deg = [5.0, 4.5, 3.6]
scale_pct = [0.5, 0.1, 0.2]
bias_beam = [0.0005, 0.0002, 0.0001, 0.0005]
dvl_std = 0.0050
gnss_std = 0.005

[[etc]]
name = "ETC2"
euler_deg = [4.2, 5.0, 3.0]
scale_pct = [0.2, 0.1, 0.3]
bias_beam = [0.0003, 0.0001, 0.0002, 0.0005]
dvl_std = 0.0030
gnss_std = 0.005
"""

TRAIN_TOML = """\
# train_resalign config of the bad-input cases: one tiny epoch.
data = "pack.h5"
out = "run"
epochs = 1
batch_size = 8
lr = 1e-3
weight_decay = 1e-4
patience = 2
val_trajectories = [3]
seed = 1
threads = 1

[arch]
base_channels = 8
"""

PACK_TOML = """\
# dvl_pack config of the bad-input cases: 2 trajectories x 2 draws x 4 windows.
data = ["data"]
kind = "resalign"
trajectories = "1,3"
window_s = 25.0
stride_s = 5.0
draws_per_trajectory = 2
seed = 1
base = "dvl"
exclude_etcs = "etcs.toml"

[etc_ranges]
euler_deg = [-7.0, 7.0]
scale_pct = [-1.0, 1.0]
bias_beam = [-0.001, 0.001]
dvl_std = [0.0001, 0.01]
gnss_std = [0.001, 0.01]
exclusion_deg = 0.25
"""


# ---- helpers ----------------------------------------------------------------

def die(msg: str) -> None:
    print(f"run_cases: {msg}", file=sys.stderr)
    sys.exit(2)


def read_lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def write_lines(path: Path, lines: list[str]) -> None:
    path.write_text("\n".join(lines) + "\n")


def can_mount(scratch: Path) -> bool:
    """True when a tmpfs can be mounted here (root or CAP_SYS_ADMIN)."""
    probe = scratch / "mount_probe"
    probe.mkdir()
    try:
        ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(probe)],
                            capture_output=True).returncode == 0
        if ok:
            subprocess.run(["umount", str(probe)], capture_output=True)
        return ok
    except FileNotFoundError:
        return False
    finally:
        probe.rmdir()


def snapshot(root: Path) -> dict[str, str]:
    """Every path under root: 'dir', or the SHA-256 of the file (symlinks by target)."""
    snap: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            p = Path(dirpath) / d
            snap[str(p.relative_to(root))] = "dir"
        for f in filenames:
            p = Path(dirpath) / f
            rel = str(p.relative_to(root))
            if p.is_symlink():
                snap[rel] = "link:" + os.readlink(p)
                continue
            h = hashlib.sha256()
            with open(p, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
            snap[rel] = h.hexdigest()
    return snap


def diff_snapshots(before: dict[str, str], after: dict[str, str]) -> list[str]:
    out = []
    for p in sorted(set(before) | set(after)):
        if p not in before:
            out.append(f"created {p}")
        elif p not in after:
            out.append(f"removed {p}")
        elif before[p] != after[p]:
            out.append(f"changed {p}")
    return out


SPDLOG_PREFIX = re.compile(r"^\[[^\]]*\] \[[^\]]*\] \[(\w+)\] ")


def error_message(stderr: str) -> str:
    """The error lines of a tool's stderr: spdlog [error] lines, else (usage
    errors, printed by CLI11) the non-log lines."""
    errors, plain = [], []
    for line in stderr.splitlines():
        m = SPDLOG_PREFIX.match(line)
        if m:
            if m.group(1) in ("error", "critical"):
                errors.append(line[m.end():])
        elif line.strip():
            plain.append(line.strip())
    return " ".join(errors or plain)


# ---- mutations ----------------------------------------------------------------
# Each step is a table {op = "...", ...}; paths are relative to the case folder.

class Skip(Exception):
    """A case that cannot run here. `required`: what it lacks is the A-KIT data, a package
    that scripts/setup.sh installs or a tool of this build, so under CI (CI=true) it fails
    instead; only a mount that is not permitted skips there (tests/allowed_skips.txt). `out_of_scope`: the
    build was configured without what it needs (--without-torch: the tools and model cases that
    need LibTorch), so it is not a case this build can skip: it is listed, and it does not make
    the run a skip."""

    def __init__(self, why: str, required: bool = False, out_of_scope: bool = False):
        super().__init__(why)
        self.required = required
        self.out_of_scope = out_of_scope


# The tools a build without LibTorch (DVLINIT_WITH_TORCH=OFF, the sanitizer stage) does not have.
TORCH_TOOLS = {"dvl_infer", "dvl_align_eval", "train_resalign", "train_dcnet"}


class Mounts:
    """tmpfs mounts of one case, unmounted when the case ends."""

    def __init__(self, allowed: bool):
        self.allowed = allowed
        self.points: list[Path] = []
        self.read_only: list[Path] = []  # chmod'ed instead (not root, no mount)

    def mount(self, point: Path, options: str) -> None:
        if not self.allowed:
            raise Skip("mounting a tmpfs is not permitted here (needs root or CAP_SYS_ADMIN)")
        point.mkdir(parents=True, exist_ok=True)
        subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], check=True,
                       capture_output=True)
        self.points.append(point)

    def remount_ro(self, point: Path) -> None:
        subprocess.run(["mount", "-o", "remount,ro", str(point)], check=True, capture_output=True)

    def chmod_read_only(self, point: Path) -> None:
        for dirpath, dirnames, filenames in os.walk(point):
            for f in filenames:
                os.chmod(Path(dirpath) / f, 0o444)
        for dirpath, dirnames, filenames in os.walk(point, topdown=False):
            os.chmod(dirpath, 0o555)
        self.read_only.append(point)

    def release(self) -> None:
        for p in reversed(self.points):
            subprocess.run(["umount", "-l", str(p)], capture_output=True)
        self.points.clear()
        for p in self.read_only:  # writable again, so that the case folder can be removed
            for dirpath, dirnames, filenames in os.walk(p):
                os.chmod(dirpath, 0o755)
        self.read_only.clear()


def csv_set_field(case: Path, s: dict) -> None:
    f = case / s["file"]
    lines = read_lines(f)
    fields = lines[s["line"] - 1].split(",")
    fields[s["column"] - 1] = s["value"]
    lines[s["line"] - 1] = ",".join(fields)
    write_lines(f, lines)


def csv_set_line(case: Path, s: dict) -> None:
    f = case / s["file"]
    lines = read_lines(f)
    lines[s["line"] - 1] = s["text"]
    write_lines(f, lines)


def csv_delete_lines(case: Path, s: dict) -> None:
    for name in s.get("files", [s.get("file")]):
        f = case / name
        drop = set(s["lines"])
        write_lines(f, [l for i, l in enumerate(read_lines(f), 1) if i not in drop])


def csv_keep_lines(case: Path, s: dict) -> None:
    for name in s.get("files", [s.get("file")]):
        f = case / name
        write_lines(f, read_lines(f)[: s["count"]])


def csv_add_time(case: Path, s: dict) -> None:
    """Adds delta to the time (first column) of lines [from, to] (to: default last)."""
    for name in s.get("files", [s.get("file")]):
        f = case / name
        lines = read_lines(f)
        last = s.get("to", len(lines))
        for i in range(s["from"] - 1, last):
            fields = lines[i].split(",")
            fields[0] = repr(float(fields[0]) + s["delta"])
            lines[i] = ",".join(fields)
        write_lines(f, lines)


def text_write(case: Path, s: dict) -> None:
    f = case / s["path"]
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(s["text"])


def text_sub(case: Path, s: dict) -> None:
    f = case / s["file"]
    text = f.read_text()
    new, n = re.subn(s["pattern"], s["repl"], text, count=s.get("count", 1), flags=re.M)
    if n == 0:
        raise RuntimeError(f"sub: pattern {s['pattern']!r} not found in {s['file']}")
    f.write_text(new)


def path_remove(case: Path, s: dict) -> None:
    p = case / s["path"]
    shutil.rmtree(p) if p.is_dir() else p.unlink()


def byte_truncate(case: Path, s: dict) -> None:
    f = case / s["file"]
    size = f.stat().st_size
    keep = int(size * s["fraction"]) if "fraction" in s else s["bytes"]
    os.truncate(f, keep)


def h5_edit(case: Path, s: dict) -> None:
    try:
        import h5py  # noqa: F401  (Debian's python3-h5py)
        import numpy as np
    except ImportError:
        raise Skip("h5py is not importable by this python (apt-get install python3-h5py)", required=True)
    with h5py.File(case / s["file"], "r+") as f:
        action = s["action"]
        if action == "delete":
            del f[s["dataset"]]
        elif action == "retype":  # same values, another dtype
            data = f[s["dataset"]][...]
            del f[s["dataset"]]
            f.create_dataset(s["dataset"], data=data.astype(s["dtype"]))
        elif action == "reshape":  # drop the last index of one axis
            data = f[s["dataset"]][...]
            axis = s["axis"]
            data = np.take(data, range(data.shape[axis] - 1), axis=axis)
            del f[s["dataset"]]
            f.create_dataset(s["dataset"], data=data)
        elif action == "set_value":  # one element: index list, value (may be "nan")
            ds = f[s["dataset"]]
            data = ds[...]
            data[tuple(s["index"])] = float(s["value"])
            ds[...] = data
        elif action == "set_attr":
            v = s["value"]
            f.attrs[s["name"]] = np.int32(v) if s.get("dtype") == "int32" else v
        elif action == "del_attr":
            del f.attrs[s["name"]]
        else:
            raise RuntimeError(f"h5: unknown action {action}")
    # The edit leaves dvl_pack's digest (PROTOCOL section 6) stale: blank the user block, so that
    # the file is a pack without a digest, as an h5py-written one, and its schema is what is read.
    with open(case / s["file"], "r+b") as fh:
        if fh.read(20) == b"dvlinit-pack-digest\n":
            fh.seek(0)
            fh.write(b"\0" * 512)


def zip_rewrite(case: Path, s: dict) -> None:
    """TorchScript files are zip archives: drop a member, or edit metadata.json."""
    f = case / s["file"]
    src = zipfile.ZipFile(f)
    tmp = f.with_suffix(".rewrite")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith(s["member"]):
                if s["op"] == "zip_drop":
                    continue
                if "text" in s:
                    data = s["text"].encode()
                else:
                    meta = json.loads(data)
                    meta.update(s.get("set", {}))
                    data = json.dumps(meta, indent=2).encode()
            dst.writestr(info, data)
    src.close()
    tmp.replace(f)


def make_dir(case: Path, s: dict) -> None:
    (case / s["path"]).mkdir(parents=True, exist_ok=True)


def copy_path(case: Path, s: dict) -> None:
    src, dst = case / s["from"], case / s["to"]
    if src.is_dir():
        shutil.copytree(src, dst, dirs_exist_ok=True)
    else:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def mount_readonly(case: Path, s: dict, mounts: Mounts) -> None:
    """Turns the folder into a read-only tmpfs holding the same files. As root a
    mode of 0555 would not stop a write, so a mount is the only honest way;
    without mount permission a user who is not root gets the mode instead."""
    point = case / s["path"]
    if not mounts.allowed and os.geteuid() != 0:  # the mode bits hold for a user who is not root
        point.mkdir(parents=True, exist_ok=True)
        mounts.chmod_read_only(point)
        return
    keep = case / (s["path"] + ".orig")
    if point.exists():
        point.rename(keep)
    mounts.mount(point, "size=4m")
    if keep.exists():
        shutil.copytree(keep, point, dirs_exist_ok=True)
        shutil.rmtree(keep)
    mounts.remount_ro(point)


def mount_full(case: Path, s: dict, mounts: Mounts) -> None:
    """A small tmpfs at path, filled with a filler file up to `free` bytes."""
    point = case / s["path"]
    size = s.get("size", 64 * 1024)
    mounts.mount(point, f"size={size}")
    filler = size - s.get("free", 4096)
    with open(point / "filler.bin", "wb") as fh:
        fh.write(b"\0" * filler)
    if "copy_into" in s:  # e.g. a log that must sit on the full disk too
        for item in s["copy_into"]:
            copy_path(case, {"from": item, "to": str(Path(s["path"]) / Path(item).name)})


MUTATIONS = {
    "set_field": csv_set_field,
    "set_line": csv_set_line,
    "delete_lines": csv_delete_lines,
    "keep_lines": csv_keep_lines,
    "add_time": csv_add_time,
    "write": text_write,
    "sub": text_sub,
    "remove": path_remove,
    "truncate": byte_truncate,
    "h5": h5_edit,
    "zip_drop": zip_rewrite,
    "zip_edit": zip_rewrite,
    "mkdir": make_dir,
    "copy": copy_path,
}
MOUNT_MUTATIONS = {"mount_ro": mount_readonly, "mount_full": mount_full}


# ---- fixtures -------------------------------------------------------------------

class Fixtures:
    """Good inputs, built once; a case lists the ones it uses and gets a copy."""

    def __init__(self, root: Path, bin_dir: Path, src: Path, akit: Path | None, without_torch: bool = False):
        self.root, self.bin, self.src, self.akit = root, bin_dir, src, akit
        self.without_torch = without_torch  # the build was configured without LibTorch
        self.built: dict[str, Path | None] = {}
        self.why: dict[str, str] = {}

    def tool(self, name: str) -> Path:
        return self.bin / name

    def run(self, *args: str, cwd: Path) -> None:
        r = subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                           timeout=TIMEOUT_S, env=tool_env())
        if r.returncode != 0:
            raise RuntimeError(f"building a fixture failed: {' '.join(map(str, args))}\n{r.stderr}")

    def get(self, name: str) -> Path:
        """The folder of fixture `name`; raises Skip when it cannot be built."""
        if name not in self.built:
            try:
                self.built[name] = self._build(name)
            except Skip as e:
                self.built[name] = None
                self.why[name] = e
        if self.built[name] is None:
            raise Skip(str(self.why[name]), self.why[name].required, self.why[name].out_of_scope)
        return self.built[name]

    def need_tool(self, name: str) -> None:
        if not self.tool(name).exists():
            out = self.without_torch and name in TORCH_TOOLS
            raise Skip(f"{name} is not built in {self.bin}", required=not out, out_of_scope=out)

    def _build(self, name: str) -> Path:
        d = self.root / name
        d.mkdir()
        if name == "sim":  # data/Trajectory1 and 3: straight, 40 s at 1 Hz (40 rows)
            self.need_tool("dvl_simulate")
            for tid in (1, 3):
                self.run(self.tool("dvl_simulate"), "--scenario", "straight", "--id", str(tid),
                         "--duration-s", "40", "--rate-hz", "1", "--seed", str(tid), "--out", "data", cwd=d)
        elif name == "sim05hz":  # data/Trajectory1 at 0.5 Hz, 120 s
            self.need_tool("dvl_simulate")
            self.run(self.tool("dvl_simulate"), "--scenario", "straight", "--id", "1", "--duration-s", "120",
                     "--rate-hz", "0.5", "--out", "data", cwd=d)
        elif name == "sim2hz":  # data/Trajectory1 at 2 Hz, 40 s
            self.need_tool("dvl_simulate")
            self.run(self.tool("dvl_simulate"), "--scenario", "straight", "--id", "1", "--duration-s", "40",
                     "--rate-hz", "2", "--out", "data", cwd=d)
        elif name == "csv":  # log.csv (with reference columns) and log_noref.csv, from sim
            sim = self.get("sim") / "data" / "Trajectory1" / "DVL_trajectory1.csv"
            rows = [l.split(",") for l in read_lines(sim)[1:]]
            write_lines(d / "log.csv", ["time,dvl_x,dvl_y,dvl_z,ref_x,ref_y,ref_z"] +
                        [",".join(r + [repr(float(x) * 1.001) for x in r[1:]]) for r in rows])
            write_lines(d / "log_noref.csv", ["time,dvl_x,dvl_y,dvl_z"] + [",".join(r) for r in rows])
            if self.tool("dvl_infer").exists():  # control: both logs are good
                self.run(self.tool("dvl_infer"), "--method", "baseline", "--calib", "log.csv", "--apply",
                         "log_noref.csv", "--out", str(self.root / "control_csv"), cwd=d)
        elif name == "etcs":  # etcs.toml: two ETCs (line numbers are part of the cases)
            (d / "etcs.toml").write_text(ETCS_TOML)
        elif name == "bags":  # log.bag (the sim log as a vehicle logs it) and bags with one defect each
            sim = self.get("sim")
            r = subprocess.run(["/usr/bin/python3", "-c", "import rosbag, geometry_msgs.msg, nav_msgs.msg"],
                               capture_output=True)
            if r.returncode != 0:
                raise Skip("/usr/bin/python3 cannot import rosbag (python3-rosbag, python3-geometry-msgs, python3-nav-msgs)",
                           required=True)
            make = self.src / "tests" / "python" / "make_bags.py"
            self.run("/usr/bin/python3", make, sim / "data", "1", "log.bag", "--jitter-s", "0.04", cwd=d)
            # the DVL twist in its own axes in frame dvl_link, and no /tf_static: axes not stated
            self.run("/usr/bin/python3", make, sim / "data", "1", "dvl_link.bag", "--dvl-axes", "frd", cwd=d)
            self.run("/usr/bin/python3", "-c", BAD_BAGS, cwd=d)
            if self.tool("dvl_infer").exists():  # control: the good bag initializes
                self.run(self.tool("dvl_infer"), "--method", "baseline", "--calib", "log.bag", "--out",
                         str(self.root / "control_bag"), cwd=d)
        elif name == "sensor":  # sensor.toml: a sensor profile (line numbers are part of the cases)
            (d / "sensor.toml").write_text(SENSOR_TOML)
        elif name == "configs":  # train.toml, pack.toml: tiny runs (line numbers are part of the cases)
            (d / "train.toml").write_text(TRAIN_TOML)
            (d / "pack.toml").write_text(PACK_TOML)
        elif name == "pack":  # pack.h5 from pack.toml, then train.toml on it: both configs are good
            self.need_tool("dvl_pack")
            for use in ("sim", "etcs", "configs"):
                shutil.copytree(self.get(use), d, dirs_exist_ok=True)
            self.run(self.tool("dvl_pack"), "--config", "pack.toml", "--out", "pack.h5", cwd=d)
            if self.tool("train_resalign").exists():
                self.run(self.tool("train_resalign"), "--config", "train.toml", cwd=d)
            for p in list(d.iterdir()):
                if p.name != "pack.h5":
                    shutil.rmtree(p) if p.is_dir() else p.unlink()
        elif name == "pack_dcnet":  # pack_dcnet.h5, the same for DCNet
            self.need_tool("dvl_pack")
            for use in ("sim", "etcs", "configs"):
                shutil.copytree(self.get(use), d, dirs_exist_ok=True)
            self.run(self.tool("dvl_pack"), "--config", "pack.toml", "--kind", "dcnet", "--out",
                     "pack_dcnet.h5", cwd=d)
            for p in list(d.iterdir()):
                if p.name != "pack_dcnet.h5":
                    shutil.rmtree(p) if p.is_dir() else p.unlink()
        elif name == "models":  # models/resalignnet.pt, models/dcnet.pt, models/install.json
            pre = self.src / "models" / "pretrained"
            (d / "models").mkdir()
            for f in ("resalignnet.pt", "dcnet.pt"):
                if not (pre / f).exists():
                    raise Skip(f"no pretrained {f} in {pre}", required=True)
                shutil.copy(pre / f, d / "models" / f)
            shutil.copy(pre / "install" / "install_traj1.json", d / "models" / "install.json")
            if self.tool("dvl_infer").exists():  # control: the models run on the simulated log
                self.run(self.tool("dvl_infer"), "--calib", str(self.get("sim") / "data" / "Trajectory1"),
                         "--resalign", "models/resalignnet.pt", "--dcnet", "models/dcnet.pt",
                         "--out", str(self.root / "control_infer"), cwd=d)
        elif name == "akit":  # data/Trajectory7: the first 40 rows of the real trajectory 7
            if self.akit is None:
                raise Skip("no A-KIT data (set DVLINIT_AKIT_DIR or pass --akit-dir)", required=True)
            t = d / "data" / "Trajectory7"
            t.mkdir(parents=True)
            for f in ("DVL_trajectory7.csv", "GT_trajectory7.csv"):
                src = self.akit / "Trajectory7" / f
                if not src.exists():
                    raise Skip(f"no {src}", required=True)
                write_lines(t / f, read_lines(src)[:41])
        else:
            raise RuntimeError(f"unknown fixture {name}")
        return d


def tool_env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DVLINIT_AKIT_DIR", None)  # tools default --data to it; cases say what they read
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


# ---- one case -----------------------------------------------------------------------

class Result:
    def __init__(self, case: dict, status: str, detail: str = "", message: str = "", seconds: float = 0.0,
                 required: bool = False, out_of_scope: bool = False):
        self.case, self.status, self.detail, self.message, self.seconds = case, status, detail, message, seconds
        self.required = required  # a SKIP for want of the data or a package setup installs
        self.out_of_scope = out_of_scope  # a SKIP of what this build was configured without


def run_case(case: dict, fx: Fixtures, work: Path, mount_ok: bool) -> Result:
    name = case["name"]
    t0 = time.monotonic()
    cdir = work / name
    cdir.mkdir()
    mounts = Mounts(mount_ok)
    try:
        try:
            if not fx.tool(case["tool"]).exists():
                out = fx.without_torch and case["tool"] in TORCH_TOOLS
                raise Skip(f"{case['tool']} is not built in {fx.bin}", required=not out, out_of_scope=out)
            if case.get("group") == "model" and not fx.tool("train_resalign").exists():
                # A build without LibTorch (the sanitizer build) has the tools but cannot load models.
                raise Skip(f"this build has no LibTorch ({fx.bin} has no train_resalign); model cases need it",
                           required=not fx.without_torch, out_of_scope=fx.without_torch)
            for use in case.get("uses", []):
                shutil.copytree(fx.get(use), cdir, dirs_exist_ok=True)
            for step in case.get("prepare", []):
                op = step["op"]
                if op in MOUNT_MUTATIONS:
                    MOUNT_MUTATIONS[op](cdir, step, mounts)
                else:
                    MUTATIONS[op](cdir, step)
        except Skip as e:
            return Result(case, "SKIP", str(e), seconds=time.monotonic() - t0, required=e.required,
                          out_of_scope=e.out_of_scope)
        subst = {"src": str(fx.src), "pretrained": str(fx.src / "models" / "pretrained")}
        args = [a.format(**subst) for a in case["args"]]
        before = snapshot(cdir)
        try:
            r = subprocess.run([str(fx.tool(case["tool"]))] + args, cwd=cdir, capture_output=True, text=True,
                               timeout=case.get("timeout", TIMEOUT_S), env=tool_env())
            rc, stderr = r.returncode, r.stderr
        except subprocess.TimeoutExpired as e:
            rc, stderr = None, (e.stderr or b"").decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
        after = snapshot(cdir)
        message = error_message(stderr)
        problems = []
        want_rc = case.get("exit", 1)
        if rc is None:
            problems.append(f"timed out after {case.get('timeout', TIMEOUT_S)} s")
        elif rc == 0:
            problems.append("exit 0 on a bad input")
        elif rc < 0:
            problems.append(f"killed by signal {-rc} (a crash, not an error message)")
        elif rc != want_rc:
            problems.append(f"exit {rc}, expected {want_rc}")
        if not re.search(case["expect"], message, re.S):
            problems.append(f"message does not match /{case['expect']}/")
        changes = diff_snapshots(before, after)
        if changes:
            temps = [c for c in changes if re.search(r"\.tmp\.|\.staging", c)]
            problems.append(("left temp files: " if temps else "output created or changed: ") +
                            ", ".join(changes[:6]) + (" ..." if len(changes) > 6 else ""))
        status = "FAIL" if problems else "pass"
        detail = "; ".join(problems) if problems else f"exit {rc}"
        if problems:
            detail += f"\n    stderr: {stderr.strip()[-1500:]}"
        return Result(case, status, detail, message, time.monotonic() - t0)
    finally:
        mounts.release()


# ---- the table ------------------------------------------------------------------------

def md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


BEGIN_MARK, END_MARK = "<!-- bad_input:begin -->", "<!-- bad_input:end -->"


def write_markdown(path: Path, results: list[Result], command: str) -> None:
    """Writes the results table to path; when path already holds the markers
    BEGIN_MARK and END_MARK (docs/RELIABILITY.md), only the text between them
    is replaced."""
    n = {s: sum(r.status == s for r in results) for s in ("pass", "FAIL", "SKIP")}
    lines = [
        f"{len(results)} cases: {n['pass']} pass, {n['FAIL']} fail, {n['SKIP']} skipped.",
        "",
        f"Reproduce (from the checkout, after a build): `{command}`",
        "",
        "| case | tool | input | expected message | result |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        c = r.case
        if r.status == "pass":
            msg = r.message if len(r.message) <= 240 else r.message[:237] + "..."
            shown, result = f"`{md_cell(msg)}`", f"pass (exit {c.get('exit', 1)})"
        elif r.status == "SKIP":
            shown, result = f"/{md_cell(c['expect'])}/", f"SKIP: {md_cell(r.detail)}"
        else:
            shown, result = f"/{md_cell(c['expect'])}/", f"**FAIL**: {md_cell(r.detail.splitlines()[0])}"
        lines.append(f"| {c['name']} | {c['tool']} | {md_cell(c['input'])} | {shown} | {result} |")
    table = "\n".join(lines) + "\n"
    text = table
    if path.exists():
        old = path.read_text()
        b, e = old.find(BEGIN_MARK), old.find(END_MARK)
        if 0 <= b < e:
            text = old[: b + len(BEGIN_MARK)] + "\n" + table + old[e:]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def write_json(path: Path, results: list[Result], command: str, **timing) -> None:
    """Writes the counts and the timing of a run to path (JSON, atomically), e.g.
    docs/results/reliability/bad_input_timing.json, where RELIABILITY.md's figures come from."""
    n = {s: sum(r.status == s for r in results) for s in ("pass", "FAIL", "SKIP")}
    out = {"command": command, "cases": len(results), "pass": n["pass"], "fail": n["FAIL"],
           "skipped": n["SKIP"], **{k: round(v, 1) if isinstance(v, float) else v for k, v in timing.items()}}
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(out, indent=1) + "\n")
    tmp.replace(path)


def load_cases(path: Path) -> list[dict]:
    with open(path, "rb") as fh:
        cases = tomllib.load(fh)["case"]
    seen = set()
    for c in cases:
        for key in ("name", "group", "tool", "input", "args", "expect"):
            if key not in c:
                die(f"{path}: case {c.get('name', '?')}: missing key '{key}'")
        if c["name"] in seen:
            die(f"{path}: duplicate case name '{c['name']}'")
        seen.add(c["name"])
        for step in c.get("prepare", []):
            if step.get("op") not in MUTATIONS and step.get("op") not in MOUNT_MUTATIONS:
                die(f"{path}: case {c['name']}: unknown op '{step.get('op')}'")
    return cases


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin-dir", required=True, type=Path, help="folder of the built tools (BUILD/bin)")
    ap.add_argument("--source-dir", type=Path, default=HERE.parent.parent, help="the checkout (configs, models)")
    ap.add_argument("--akit-dir", type=Path, default=os.environ.get("DVLINIT_AKIT_DIR") or None,
                    help="A-KIT data folder (default: $DVLINIT_AKIT_DIR); cases that need it skip without it")
    ap.add_argument("--cases", type=Path, default=HERE / "cases.toml")
    ap.add_argument("--markdown", type=Path,
                    help="write the results table (Markdown) to this file; in a file with the markers "
                         f"{BEGIN_MARK} ... {END_MARK} only the text between them is replaced")
    ap.add_argument("--json", type=Path, help="write the counts and the wall and CPU time of the run to this "
                                              "file (JSON)")
    ap.add_argument("--only", help="run only the cases whose name matches this regex")
    ap.add_argument("--jobs", "-j", type=int, default=2, help="cases run at once (default 2)")
    ap.add_argument("--keep", action="store_true", help="keep the temp folder (printed) for inspection")
    ap.add_argument("--without-torch", action="store_true",
                    help="the build was configured without LibTorch (CMake passes it): the cases of the tools "
                         "and models that need it are out of its scope, listed but not a skip of the run")
    a = ap.parse_args()

    cases = load_cases(a.cases)
    if a.only:
        cases = [c for c in cases if re.search(a.only, c["name"])]
    akit = a.akit_dir.resolve() if a.akit_dir and a.akit_dir.is_dir() else None
    if akit is None:
        print("run_cases: no A-KIT data (DVLINIT_AKIT_DIR unset or missing): its cases will be SKIPPED")
    t0 = time.monotonic()
    base = Path(tempfile.mkdtemp(prefix="dvlinit_bad_input_"))
    results: list[Result] = []
    try:
        mount_ok = can_mount(base)
        if not mount_ok:
            print("run_cases: cannot mount a tmpfs (not root / no CAP_SYS_ADMIN): the full-disk cases will be "
                  "SKIPPED" + (", the read-only ones use file modes" if os.geteuid() != 0 else
                               " and so will the read-only ones"))
        (base / "fixtures").mkdir()
        (base / "cases").mkdir()
        fx = Fixtures(base / "fixtures", a.bin_dir.resolve(), a.source_dir.resolve(), akit, a.without_torch)
        t_fx = time.monotonic()
        for use in sorted({u for c in cases for u in c.get("uses", [])}):  # built once, before the cases
            try:
                fx.get(use)
            except Skip as e:
                print(f"run_cases: fixture {use}: {e}; its cases will be SKIPPED")
        print(f"run_cases: good inputs built and checked in {time.monotonic() - t_fx:.1f} s", flush=True)

        print_lock = threading.Lock()

        def one(c: dict) -> Result:
            r = run_case(c, fx, base / "cases", mount_ok)
            line = f"{r.status:4} {c['name']:34} {c['tool']:22} {r.seconds:5.1f} s"
            line += f"  {r.message[:150]}" if r.status == "pass" else f"  {r.detail}"
            with print_lock:
                print(line, flush=True)
            return r

        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
            results = list(pool.map(one, cases))
    finally:
        if a.keep:
            print(f"run_cases: kept {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    secs = time.monotonic() - t0
    n = {s: sum(r.status == s for r in results) for s in ("pass", "FAIL", "SKIP")}
    out_of_scope = sum(r.status == "SKIP" and r.out_of_scope for r in results)
    me, tools = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"run_cases: {len(results)} cases, {n['pass']} pass, {n['FAIL']} fail, {n['SKIP'] - out_of_scope} skipped, "
          f"{out_of_scope} out of this build's scope (no LibTorch) in {secs:.1f} s (CPU: tools {tools.ru_utime + tools.ru_stime:.1f} s, "
          f"driver {me.ru_utime + me.ru_stime:.1f} s)")
    if a.markdown:
        command = ("DVLINIT_AKIT_DIR=../shared/data/akit /usr/bin/python3 tests/bad_input/run_cases.py "
                   "--bin-dir build/bin --markdown docs/RELIABILITY.md")
        write_markdown(a.markdown, results, command)
        print(f"run_cases: wrote {a.markdown}")
    if a.json:
        write_json(a.json, results, "/usr/bin/python3 tests/bad_input/run_cases.py " + " ".join(sys.argv[1:]),
                   jobs=a.jobs, wall_s=secs, cpu_s=tools.ru_utime + tools.ru_stime + me.ru_utime + me.ru_stime,
                   cpu_tools_s=tools.ru_utime + tools.ru_stime)
        print(f"run_cases: wrote {a.json}")
    if n["FAIL"]:
        return 1
    required = [r for r in results if r.status == "SKIP" and r.required]
    if required and os.environ.get("CI") in ("true", "1"):
        print(f"run_cases: CI={os.environ['CI']}: {len(required)} case(s) could not run for want of the data, a tool or a "
              f"package setup installs (first: {required[0].case['name']}: {required[0].detail}): failing")
        return 1
    return SKIP_RETURN_CODE if n["SKIP"] > out_of_scope else 0


if __name__ == "__main__":
    sys.exit(main())
