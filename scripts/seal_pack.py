#!/usr/bin/env python3
"""Adds dvl_pack's digest to a pack written by h5py (or by an older dvl_pack), so that the
training tools check it by its SHA-256 before libhdf5 parses a byte of it, instead of reading it
in their sandbox (PROTOCOL section 6, "Pack files").

  /usr/bin/python3 scripts/seal_pack.py PACK [--out SEALED]   # needs h5py only to add a user block
  /usr/bin/python3 scripts/seal_pack.py --check PACK          # verify a sealed pack (no h5py)

A file created with a user block of 512 bytes (h5py.File(path, "w", userblock_size=512)) whose
block is still empty gets the digest header in that block. Any other HDF5 file is copied first,
object by object (h5py's copy: datasets keep their chunks, filters and attributes; the root's
attributes keep their types), into a new file with that block. The result replaces PACK, or is
written to SEALED; either way through a temporary file renamed into place, so an interrupted run
leaves PACK as it was. A pack that is already sealed is only checked (and copied to SEALED).

Seal a pack right after writing it: the digest vouches for the bytes as they are when sealed, so
it sees every later damage (a copy, a disk, a transfer), not damage that is already there.
Exit status: 0 sealed or verified, 1 a damaged or unsealable file, 2 usage."""
import argparse
import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

USER_BLOCK = 512
MAGIC = b"dvlinit-pack-digest\n"
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


class SealError(Exception):
    pass


def digest_after_block(path: Path) -> tuple[int, str]:
    """The length and SHA-256 of every byte after the user block."""
    h = hashlib.sha256()
    n = 0
    with open(path, "rb") as f:
        f.seek(USER_BLOCK)
        while chunk := f.read(1 << 20):
            h.update(chunk)
            n += len(chunk)
    return n, h.hexdigest()


def header(length: int, digest: str) -> bytes:
    text = (MAGIC.decode() + "version=1\nalgorithm=sha256\n"
            f"offset={USER_BLOCK}\nlength={length}\ndigest={digest}\n").encode()
    return text + b"\0" * (USER_BLOCK - len(text))


def check(path: Path) -> str:
    """Verifies a sealed pack as read_pack does; raises SealError naming what differs."""
    block = path.read_bytes()[:USER_BLOCK] if path.stat().st_size >= USER_BLOCK else b""
    if not block.startswith(MAGIC):
        raise SealError(f"{path}: not sealed (no {MAGIC.decode().strip()} header in its first "
                        f"{USER_BLOCK} bytes)")
    fields = dict(line.split("=", 1) for line in
                  block.split(b"\0", 1)[0].decode("ascii", "replace").splitlines()[1:] if "=" in line)
    want = {"version": "1", "algorithm": "sha256", "offset": str(USER_BLOCK)}
    for key, value in want.items():
        if fields.get(key) != value:
            raise SealError(f"{path}: digest header: {key} is {fields.get(key)!r}, expected {value!r}")
    length, digest = digest_after_block(path)
    if fields.get("length") != str(length):
        raise SealError(f"{path}: the digest header covers {fields.get('length')} bytes after the "
                        f"user block, the file has {length}: truncated or appended to")
    if fields.get("digest") != digest:
        raise SealError(f"{path}: the SHA-256 digest does not match (expected {fields.get('digest')} "
                        f"from the user block, found {digest}): the file is damaged")
    return digest


def copy_with_user_block(src: Path, dst: Path) -> None:
    """src's objects into a new HDF5 file dst with a user block of USER_BLOCK bytes."""
    try:
        import h5py
    except ImportError as e:
        raise SealError(f"{src}: adding a user block needs h5py ({e}); use /usr/bin/python3 with "
                        "python3-h5py, or write the pack with userblock_size=512") from e
    try:
        with h5py.File(src, "r") as s, h5py.File(dst, "w", userblock_size=USER_BLOCK,
                                                 libver=("v110", "v110")) as d:
            for name in s.attrs:
                d.attrs.create(name, s.attrs[name], dtype=s.attrs.get_id(name).dtype)
            for name in s:
                s.copy(s[name], d, name=name)
    except OSError as e:
        raise SealError(f"{src}: h5py cannot copy it into a file with a user block: {e}") from e


def seal(path: Path, out: Path) -> str:
    with open(path, "rb") as f:
        start = f.read(USER_BLOCK + len(HDF5_SIGNATURE))
    sealed = start.startswith(MAGIC)
    if sealed:
        digest = check(path)
        if out == path:
            return f"{path}: already sealed; the digest matches ({digest})"
    fd, tmp_name = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        if sealed:
            shutil.copyfile(path, tmp)
            how = "already sealed, its digest checked, copied"
        elif start[USER_BLOCK:].startswith(HDF5_SIGNATURE) and start[:USER_BLOCK] == b"\0" * USER_BLOCK:
            shutil.copyfile(path, tmp)  # an empty user block of the right size: fill it
            how = "its empty user block filled"
        elif start.startswith(HDF5_SIGNATURE):
            copy_with_user_block(path, tmp)
            how = "copied into a file with a 512-byte user block"
        elif start[USER_BLOCK:].startswith(HDF5_SIGNATURE):
            raise SealError(f"{path}: its {USER_BLOCK}-byte user block holds other data; not "
                            "overwritten")
        else:
            raise SealError(f"{path}: expected an HDF5 file (its signature at byte 0 or "
                            f"{USER_BLOCK}), found none")
        length, digest = digest_after_block(tmp)
        with open(tmp, "r+b") as f:
            if not sealed:
                f.write(header(length, digest))
            f.flush()
            os.fsync(f.fileno())
        check(tmp)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return f"{out}: sealed ({how}); SHA-256 {digest} over {length} bytes"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pack", type=Path, help="the pack (HDF5)")
    ap.add_argument("--out", type=Path, help="write the sealed pack here (default: replace PACK)")
    ap.add_argument("--check", action="store_true", help="only verify a sealed pack's digest")
    a = ap.parse_args()
    try:
        if not a.pack.is_file():
            raise SealError(f"{a.pack}: expected a pack file, none exists")
        if a.check:
            if a.out:
                raise SealError("--check writes nothing: drop --out")
            print(f"{a.pack}: the digest matches ({check(a.pack)})")
        else:
            print(seal(a.pack.resolve(), (a.out or a.pack).resolve()))
    except SealError as e:
        print(f"seal_pack: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
