#!/usr/bin/python3
"""Checks that a dvlinit TorchScript model runs in Python as it does in C++.

Loads MODEL with torch.jit.load, reads metadata.json through _extra_files,
feeds the raw little-endian float32 INPUT of the given shape to METHOD and
compares with the raw float32 EXPECTED output. Exit 0 when they agree within
--tol (absolute and relative), 1 when they do not, 2 on bad usage or files.
Raw float32 keeps the C++ side free of any array-file writer.
"""
import argparse
import json
import sys

import torch


def read_f32(path, shape=None):
    data = bytearray(open(path, "rb").read())
    t = torch.frombuffer(data, dtype=torch.float32).clone()
    return t.reshape(shape) if shape is not None else t


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model")
    p.add_argument("--input", required=True, help="raw float32 input file")
    p.add_argument("--shape", required=True, help="input shape, e.g. 4,6,25")
    p.add_argument("--expected", required=True, help="raw float32 expected output file")
    p.add_argument("--kind", help="required metadata kind (resalignnet or dcnet)")
    p.add_argument("--method", default="forward")
    p.add_argument("--tol", type=float, default=1e-5)
    a = p.parse_args()

    try:
        extra = {"metadata.json": ""}
        model = torch.jit.load(a.model, map_location="cpu", _extra_files=extra)
        meta = json.loads(extra["metadata.json"]) if extra["metadata.json"] else None
        shape = [int(s) for s in a.shape.split(",")]
        x = read_f32(a.input, shape)
        expected = read_f32(a.expected)
    except Exception as e:  # noqa: BLE001 - every failure to read is a usage error here
        print(f"{a.model}: {e}", file=sys.stderr)
        return 2
    if meta is None:
        print(f"{a.model}: no metadata.json", file=sys.stderr)
        return 1
    if a.kind and meta.get("kind") != a.kind:
        print(f"{a.model}: expected a {a.kind} model, got {meta.get('kind')}", file=sys.stderr)
        return 1
    if meta.get("protocol") != "dvlinit-akit-v1" or meta.get("window") != shape[2]:
        print(f"{a.model}: protocol {meta.get('protocol')} window {meta.get('window')} "
              f"do not match dvlinit-akit-v1 / {shape[2]}", file=sys.stderr)
        return 1

    model.eval()
    with torch.no_grad():
        got = getattr(model, a.method)(x)
    if got.numel() != expected.numel():
        print(f"{a.model}: {a.method} gave {tuple(got.shape)}, expected {expected.numel()} values",
              file=sys.stderr)
        return 1
    expected = expected.reshape(got.shape)
    diff = (got - expected).abs().max().item()
    ok = torch.allclose(got, expected, rtol=a.tol, atol=a.tol)
    print(f"{a.model}: {meta['kind']}.{a.method} {tuple(got.shape)} max abs diff {diff:.3g} "
          f"({'ok' if ok else 'FAIL'}, tol {a.tol:g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
