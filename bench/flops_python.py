#!/usr/bin/python3
"""The cross-check of bench_flops: the same FLOP count of one window through
each network, taken in Python from forward hooks on the Conv1d/Conv2d/Linear/
BatchNorm1d layers of bench/train_python.py's networks (their shapes as they
run), with the convention of bench/flops.cpp:
  Conv:      2 * (C_in / groups) * prod(kernel) * C_out * prod(output size), + C_out * prod(output size) with bias
  Linear:    2 * in * out, + out with bias
  BatchNorm: 2 per output element
training = 3 x forward. Also estimates what the convention leaves out (one FLOP
per element of every activation, residual add and pooling output, and the input
normalisation) as `uncounted_elementwise`.

  /usr/bin/python3 bench/flops_python.py [--window 25]
"""
import argparse
import json
import math
import os
import sys

import torch
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from train_python import DCNet, ResAlignNet  # noqa: E402


def count(net, x):
    layers, extra = [], [0]

    def hook(name):
        def f(m, inp, out):
            per = out.numel() // out.shape[0]
            if isinstance(m, (nn.Conv1d, nn.Conv2d)):
                macs = m.in_channels // m.groups * math.prod(m.kernel_size) * per
                fl = 2 * macs + (per if m.bias is not None else 0)
                extra[0] += per  # the activation or residual add after it
                kind = "conv"
            elif isinstance(m, nn.Linear):
                fl = 2 * m.in_features * m.out_features + (m.out_features if m.bias is not None else 0)
                extra[0] += m.out_features
                kind = "linear"
            elif isinstance(m, nn.MaxPool1d):
                extra[0] += per * m.kernel_size
                return
            else:
                fl = 2 * per
                kind = "batchnorm"
            layers.append({"name": name, "type": kind, "flops": fl, "output": list(out.shape)})
        return f

    for name, m in net.named_modules():
        if isinstance(m, (nn.Conv1d, nn.Conv2d, nn.Linear, nn.BatchNorm1d, nn.MaxPool1d)):
            m.register_forward_hook(hook(name))
    net.eval()
    with torch.no_grad():
        net(x)
    total = sum(l["flops"] for l in layers)
    extra[0] += 2 * x.numel()  # input normalisation
    return {"forward_flops": total, "train_flops": 3 * total,
            "parameters": sum(p.numel() for p in net.parameters()),
            "uncounted_elementwise": extra[0], "layers": layers}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--window", type=int, default=25)
    a = ap.parse_args()
    x = torch.zeros(1, 6, a.window)
    print(json.dumps({"window": a.window, "resalignnet": count(ResAlignNet(), x),
                      "dcnet": count(DCNet(a.window), x)}))


if __name__ == "__main__":
    main()
