#!/usr/bin/env python3
"""Interop check of a dvl_pack file (PROTOCOL section 6) with h5py.

Usage: check_pack_h5py.py FILE.h5
Checks datasets, dtypes, shapes and attributes; prints "n <N> window <W>" and
"checksum <float64 sum of /inputs>" for the C++ test to compare. Exit 1 on failure.
"""
import sys

import h5py
import numpy as np


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main(path):
    with h5py.File(path, "r") as f:
        for key in ("protocol", "window", "rate_hz", "seed", "source", "kind"):
            if key not in f.attrs:
                fail("attribute %s missing" % key)
        protocol = f.attrs["protocol"]
        if isinstance(protocol, bytes):
            protocol = protocol.decode()
        if protocol != "dvlinit-akit-v1":
            fail("protocol %r" % protocol)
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
        print("n %d window %d" % (n, w))
        print("checksum %.17g" % data.astype(np.float64).sum())


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1])
