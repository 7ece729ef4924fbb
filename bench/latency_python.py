#!/usr/bin/python3
"""Reference for bench_latency: the same two networks in eager Python PyTorch
(ResAlignNet as bench/train_python.py; DCNet with the default sizes of
models/dcnet.hpp), batch 1, the same chain (ResAlignNet, rotate the DVL, DCNet),
median and p99 over N calls, and batched throughput at batch 256.

  /usr/bin/python3 bench/latency_python.py --calls 1000 --threads 1
"""
import argparse
import json
import math
import os
import sys
import time

import torch
from torch import nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from train_python import ResAlignNet  # noqa: E402


class DCNet(nn.Module):
    def __init__(self, w):
        super().__init__()
        self.h1 = nn.ModuleList([nn.Conv1d(3, 32, 3, dilation=3), nn.Conv1d(32, 32, 3)])
        self.h2 = nn.ModuleList([nn.Conv2d(1, 16, (2, 3), dilation=(3, 1)), nn.Conv2d(16, 16, (1, 3)),
                                 nn.Conv2d(16, 16, (1, 3))])
        feats = 32 * (w - 8) + 16 * 3 * (w - 6)
        self.fc = nn.ModuleList([nn.Linear(feats, 128), nn.Linear(128, 256), nn.Linear(256, 128), nn.Linear(128, 6)])

    def forward(self, x):
        d = x[:, 3:] - x[:, :3]
        for c in self.h1:
            d = F.leaky_relu(c(d), 0.05)
        s = x.unsqueeze(1)
        for c in self.h2:
            s = F.leaky_relu(c(s), 0.05)
        z = torch.cat([d.flatten(1), s.flatten(1)], 1)
        for l in self.fc[:-1]:
            z = F.leaky_relu(l(z), 0.05)
        return self.fc[-1](z) * 0.01


def euler_matrix(e):
    r, p, y = [math.radians(v) for v in e]
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return torch.tensor([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--window", type=int, default=25)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    ra = ResAlignNet(torch.zeros(6), torch.ones(6)).eval()
    dc = DCNet(a.window).eval()
    x = torch.randn(1, 6, a.window)

    def full(x):
        with torch.no_grad():
            e = ra(x)[0].tolist()
            T = euler_matrix(e)
            u = torch.einsum("ij,bjw->biw", T, x[:, 3:])
            return dc(torch.cat([x[:, :3], u], 1))

    for _ in range(20):
        full(x)
    us = []
    for _ in range(a.calls):
        t0 = time.perf_counter()
        full(x)
        us.append(1e6 * (time.perf_counter() - t0))
    us.sort()
    xb = torch.randn(256, 6, a.window)
    with torch.no_grad():
        for _ in range(3):
            dc(xb + ra(xb).sum() * 0)
        t0 = time.perf_counter()
        for _ in range(20):
            dc(xb + ra(xb).sum() * 0)
        s = time.perf_counter() - t0
    print(json.dumps({"impl": "python-eager", "threads": a.threads, "calls": a.calls, "median_us": us[len(us) // 2],
                      "p99_us": us[int(0.99 * (len(us) - 1))], "batch256_windows_per_s": 20 * 256 / s}))


if __name__ == "__main__":
    main()
