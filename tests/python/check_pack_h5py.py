#!/usr/bin/env python3
"""Interop check of a dvl_pack file (PROTOCOL section 6) with h5py.

Usage: check_pack_h5py.py FILE.h5 OUTDIR
Checks datasets, dtypes, shapes and attributes, then writes what h5py read for
the C++ test to compare with its own reader, element by element: every dataset
of the window table as raw little-endian C-order bytes, OUTDIR/<name>.bin ("/"
as "."), and the attributes as OUTDIR/attrs.json. Exit 1 on failure.
"""
import json
import os
import sys

import h5py
import numpy as np


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main(path, out):
    with h5py.File(path, "r") as f:
        for key in ("protocol", "window", "rate_hz", "seed", "source", "kind"):
            if key not in f.attrs:
                fail("attribute %s missing" % key)
        protocol = f.attrs["protocol"]
        if isinstance(protocol, bytes):
            protocol = protocol.decode()
        x = f["inputs"]
        if x.dtype != np.float32 or x.ndim != 3 or x.shape[1] != 6:
            fail("/inputs dtype %s shape %s" % (x.dtype, x.shape))
        n, _, w = x.shape
        if int(f.attrs["window"]) != w:
            fail("window attribute %s != %d" % (f.attrs["window"], w))
        if x.chunks is None or x.compression != "gzip":
            fail("/inputs is not chunked and deflated")
        expected = {
            "targets/euler_deg": (np.float32, (n, 3)),
            "targets/scale": (np.float32, (n, 3)),
            "targets/bias_beam": (np.float32, (n, 4)),
            "meta/trajectory": (np.int32, (n,)),
            "meta/etc_index": (np.int32, (n,)),
            "meta/start_index": (np.int32, (n,)),
        }
        for name, (dtype, shape) in expected.items():
            d = f[name]
            if d.dtype != dtype or d.shape != shape:
                fail("/%s dtype %s shape %s, expected %s %s" % (name, d.dtype, d.shape,
                                                                np.dtype(dtype), shape))
        data = x[...]
        if not np.all(np.isfinite(data)):
            fail("/inputs has non-finite values")
        for name in ["inputs"] + list(expected):
            a = f[name][...]
            with open(os.path.join(out, name.replace("/", ".") + ".bin"), "wb") as o:
                o.write(a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes(order="C"))
        attrs = {}
        for key in ("protocol", "kind", "source"):
            v = f.attrs[key]
            attrs[key] = v.decode() if isinstance(v, bytes) else str(v)
        attrs.update(n=int(n), window=int(w), rate_hz=float(f.attrs["rate_hz"]), seed=int(f.attrs["seed"]))
        with open(os.path.join(out, "attrs.json"), "w") as o:
            json.dump(attrs, o)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
