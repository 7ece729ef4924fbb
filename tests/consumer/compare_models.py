#!/usr/bin/python3
"""The installed models give the same numbers in C++ as in Python (tests/consumer/run.sh, step 3):
writes a fixed, seeded input [B, 6, W] (float32, drawn around the models' input normalisation),
runs `consumer_neural --models-io` on it (LibTorch's torch::jit::load of the installed
resalignnet.pt and dcnet.pt, forward and predict), and checks every output against Python's
torch.jit.load of the same files on the same input: within 1e-6 absolute, each method the file
has given by both.

    /usr/bin/python3 tests/consumer/compare_models.py CONSUMER_NEURAL DATA_DIR WORK_DIR

Exit status: 0 when all agree, 1 when one differs or is missing, 77 when /usr/bin/python3 cannot
import torch (CTest's Skipped; under CI=true a failure, since scripts/setup.sh installs it).
"""
import json
import os
import subprocess
import sys
import zipfile

TOLERANCE = 1e-6
BATCH = 4
SEED = 2029
KINDS = ("resalignnet", "dcnet")
METHODS = ("forward", "predict")


def fail(msg):
    print("compare_models: FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def read_outputs(path):
    """{(kind, method): list of (shape, values)} of consumer_neural's OUT file."""
    out = {}
    with open(path) as f:
        for line in f:
            tok = line.split()
            kind, method, ndim = tok[0], tok[1], int(tok[2])
            shape = tuple(int(t) for t in tok[3:3 + ndim])
            out[(kind, method)] = (shape, [float(t) for t in tok[3 + ndim:]])
    return out


def metadata_window(pt):
    """The window W [samples] of a model file (its extra/metadata.json)."""
    with zipfile.ZipFile(pt) as z:
        name = next(n for n in z.namelist() if n.endswith("extra/metadata.json"))
        return int(json.loads(z.read(name))["window"])


def main():
    if len(sys.argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    consumer, data, work = sys.argv[1:]
    try:
        import numpy as np
        import torch
    except ImportError as e:
        if os.environ.get("CI") in ("true", "1"):
            fail(f"/usr/bin/python3 cannot import torch and numpy ({e}; CI: scripts/setup.sh installs them)")
        print(f"compare_models: SKIP: /usr/bin/python3 cannot import torch and numpy ({e})")
        return 77
    torch.set_num_threads(1)  # as consumer_neural: the same order of the sums
    models = os.path.join(data, "models", "pretrained")
    loaded = {k: torch.jit.load(os.path.join(models, k + ".pt"), map_location="cpu").eval() for k in KINDS}
    window = metadata_window(os.path.join(models, "resalignnet.pt"))
    rng = np.random.default_rng(SEED)
    # Around the speeds the models were trained on (2 m/s forward), with some spread on each axis.
    mean = np.array([1.9, 0.0, 0.0, 1.9, 0.0, 0.0], dtype=np.float64)[None, :, None]
    std = np.array([0.5, 0.15, 0.03, 0.5, 0.2, 0.04], dtype=np.float64)[None, :, None]
    x = (mean + std * rng.standard_normal((BATCH, 6, window))).astype(np.float32)
    inp, outp = os.path.join(work, "models_in.txt"), os.path.join(work, "models_out.txt")
    with open(inp, "w") as f:
        f.write(f"{BATCH} 6 {window}\n")
        f.write(" ".join(f"{v:.9g}" for v in x.ravel()) + "\n")
    env = dict(os.environ, DVLINIT_DATA_DIR=data)
    r = subprocess.run([consumer, "--models-io", inp, outp], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{consumer} --models-io exited {r.returncode}: {r.stderr.strip()}")
    cpp = read_outputs(outp)
    xt = torch.from_numpy(x)
    worst = 0.0
    with torch.no_grad():
        for kind in KINDS:
            for method in METHODS:
                if not hasattr(loaded[kind], method):
                    if (kind, method) in cpp:
                        fail(f"{kind}.pt has no {method} in Python, but C++ ran one")
                    continue
                if (kind, method) not in cpp:
                    fail(f"{kind}.pt: C++ gave no output of {method}")
                py = getattr(loaded[kind], method)(xt).to(torch.float32).numpy()
                shape, values = cpp[(kind, method)]
                if tuple(py.shape) != shape:
                    fail(f"{kind}.{method}: shape {shape} in C++, {tuple(py.shape)} in Python")
                diff = float(np.abs(np.asarray(values, dtype=np.float64).reshape(shape) - py).max())
                worst = max(worst, diff)
                print(f"compare_models: {kind}.{method} {list(shape)}: max |C++ - Python| = {diff:.3g}")
                if not diff <= TOLERANCE:
                    fail(f"{kind}.{method}: C++ and Python differ by {diff:.3g} (> {TOLERANCE:g}) on the "
                         f"same input ({inp})")
    print(f"compare_models: C++ and Python agree within {TOLERANCE:g} (worst {worst:.3g}) on {models}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
