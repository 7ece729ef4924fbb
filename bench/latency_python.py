#!/usr/bin/python3
"""The Python references of bench_latency: the whole neural pipeline in eager
PyTorch, or (--jit) the shipped TorchScript files run from Python with
torch.jit.load, what a Python user deploys. The two networks of bench/train_python.py (the layers of
models/src/resalignnet.cpp and dcnet.cpp, BatchNorm as layers) get the weights
of the pretrained TorchScript files (the exported ResAlignNet has its BN folded
into the convolutions: the BN layers here get weight 1, bias the folded bias,
mean 0, variance 1 - eps); their outputs are checked against the TorchScript
files before timing (`max_abs_diff_vs_torchscript`).

Timed like NeuralInitializer::full: a [1, 6, W] window -> ResAlignNet -> Euler
angles -> T_d^b (double) -> u = T_d^b v_d_meas -> DCNet -> k, b as Python
floats; inference mode, batch 1; median and p99 over N calls after 20 warm-up
calls. Then batched throughput: both networks at batch 256 (windows/s).

  /usr/bin/python3 bench/latency_python.py --calls 1000 --threads 1 [--models models/pretrained] [--jit]

--jit: the same pipeline through torch.jit.load(...) of resalignnet.pt and dcnet.pt (eval mode,
inference mode, the default profiling executor warmed up by the same 20 calls).
"""
import argparse
import json
import math
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from train_python import DCNet, ResAlignNet  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def conv_weight(sd, short, key, in_channels):
    """The folded weight of a conv layer; a layer exported as a short-convolution matrix
    (metadata "short_conv") gets its taps back from the matrix, the taps no sample meets at the
    window as zeros (the same function at that window)."""
    if key + "_w" in sd:
        return sd[key + "_w"], sd[key + "_b"]
    p = short[key]
    m = sd[key + "_m"]
    lout, used, k = p["length_out"], p["used"], p["kernel"]
    cout = m.shape[0] // lout
    blocks = m.view(cout, lout, in_channels, used)
    w = torch.zeros(cout, in_channels, k)
    taps = torch.tensor(p["taps"]).view(lout, used)
    for to in range(lout):
        for t in range(used):
            w[:, :, taps[to, t]] = blocks[:, to, :, t]
    return w, sd[key + "_b"].view(cout, lout)[:, 0]


def load_resalignnet(path):
    extra = {"metadata.json": ""}
    sd = torch.jit.load(path, _extra_files=extra).state_dict()
    meta = json.loads(extra["metadata.json"])
    short = meta.get("short_conv", {})
    # A 1-sigma head (arch.uncertainty) doubles the last layer; forward gives the angles alone.
    net = ResAlignNet(prealign=meta["architecture"].get("prealign", False), outputs=sd["fc_w"].shape[0])
    convs = [(net.stem[0], net.stem[1], "stem")]
    for i, b in enumerate(net.blocks):
        convs += [(b.conv1, b.bn1, f"block{i}_conv1"), (b.conv2, b.bn2, f"block{i}_conv2")]
        if b.has_proj:
            convs.append((b.short[0], b.short[1], f"block{i}_shortcut"))
    with torch.no_grad():
        for conv, bn, key in convs:
            w, b = conv_weight(sd, short, key, conv.in_channels)
            conv.weight.copy_(w)
            bn.weight.fill_(1.0)
            bn.bias.copy_(b)
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)
        net.fc.weight.copy_(sd["fc_w"])
        net.fc.bias.copy_(sd["fc_b"])
        net.input_mean.copy_(sd["input_mean"])
        net.input_std.copy_(sd["input_std"])
    return net.eval()


def load_dcnet(path, window):
    sd = torch.jit.load(path).state_dict()
    net = DCNet(window, outputs=sd["fc3_w"].shape[0])
    fcs = list(net.hidden) + [net.out]
    with torch.no_grad():
        for i, c in enumerate(net.head1):
            if f"head1_{i}_m" in sd:  # the dilated layer, exported as [C_out, k * C_in] (tap-major)
                cout, cin, k = c.weight.shape
                c.weight.copy_(sd[f"head1_{i}_m"].view(cout, k, cin).permute(0, 2, 1))
            else:
                c.weight.copy_(sd[f"head1_{i}_w"])
            c.bias.copy_(sd[f"head1_{i}_b"].flatten())
        for i, c in enumerate(net.head2):
            # The first layer is exported as an undilated [C_out, 2, 1, k] conv over the rows
            # viewed as [2, 3]: the same numbers as the [C_out, 1, 2, k] weight.
            c.weight.copy_(sd[f"head2_{i}_w"].reshape(c.weight.shape))
            c.bias.copy_(sd[f"head2_{i}_b"])
        for i, l in enumerate(fcs):
            l.weight.copy_(sd[f"fc{i}_w"])
            l.bias.copy_(sd[f"fc{i}_b"])
        for k in ("input_mean", "input_std", "diff_std", "output_scale"):
            getattr(net, k).copy_(sd[k])
    return net.eval()


def euler_matrix(e):
    """T_d^b of [phi, theta, psi] in degrees: R_z(psi) R_y(theta) R_x(phi) (core/geometry.hpp)."""
    r, p, y = [math.radians(v) for v in e]
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return torch.tensor([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]], dtype=torch.float64)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--models", default=os.path.join(HERE, "..", "models", "pretrained"))
    ap.add_argument("--jit", action="store_true", help="run the TorchScript files (torch.jit.load) instead")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    ra_file, dc_file = os.path.join(a.models, "resalignnet.pt"), os.path.join(a.models, "dcnet.pt")
    w = 25
    if a.jit:
        ra, dc = torch.jit.load(ra_file).eval(), torch.jit.load(dc_file).eval()
    else:
        ra, dc = load_resalignnet(ra_file), load_dcnet(dc_file, w)
    torch.manual_seed(1)
    # The same kind of window as bench_latency: 2 m/s forward, small noise.
    ref = torch.randn(1, 3, w, dtype=torch.float64) * 0.05
    ref[:, 0] += 2.0
    dvl = torch.randn(1, 3, w, dtype=torch.float64) * 0.05
    dvl[:, 0] += 2.0
    dvl[:, 1] += 0.1
    x = torch.cat([ref, dvl], 1).float()
    with torch.inference_mode():
        xb = torch.randn(256, 6, w) * 0.1 + x
        diff = max((ra(xb) - torch.jit.load(ra_file)(xb)).abs().max().item(),
                   (dc(xb) - torch.jit.load(dc_file)(xb)).abs().max().item() / 0.01)

    def full(ref, dvl):
        with torch.inference_mode():
            e = ra(torch.cat([ref, dvl], 1).float()).double().mean(0).tolist()
            T = euler_matrix(e)
            u = torch.einsum("ij,bjw->biw", T, dvl)
            terms = dc(torch.cat([ref, u], 1).float()).double().mean(0).tolist()
            return T, terms[0:3], terms[3:6]

    for _ in range(20):
        full(ref, dvl)
    us = []
    for _ in range(a.calls):
        t0 = time.perf_counter()
        full(ref, dvl)
        us.append(1e6 * (time.perf_counter() - t0))
    us.sort()
    xb = torch.randn(256, 6, w)
    reps = 20
    with torch.inference_mode():
        for _ in range(3):
            dc(xb + ra(xb).sum() * 0)
        t0 = time.perf_counter()
        for _ in range(reps):
            dc(xb + ra(xb).sum() * 0)  # the data dependency of the pipeline, at no cost
        s = time.perf_counter() - t0
    print(json.dumps({"impl": "python-jit" if a.jit else "python-eager", "threads": a.threads, "calls": a.calls, "median_us": us[len(us) // 2],
                      "p99_us": us[int(0.99 * (len(us) - 1))], "batch256_windows_per_s": reps * 256 / s,
                      "max_abs_diff_vs_torchscript": diff, "torch": torch.__version__}))


if __name__ == "__main__":
    main()
