#!/usr/bin/python3
"""The reference for dvlinit's training throughput: the same ResAlignNet (1D
ResNet-18 with the stored input normalisation), the same Adam, weight decay,
gradient clipping, batch and data path (a pack read with h5py into memory,
shuffled, index_select batches) in Python PyTorch (Debian's python3-torch,
the same LibTorch version).

  /usr/bin/python3 bench/train_python.py PACK.h5 --batch 64 --threads 2 --samples 12800
Prints one JSON line: {"samples_per_s": ..., ...}.
"""
import argparse
import json
import time

import h5py
import torch
from torch import nn


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv1d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm1d(cout)
        self.conv2 = nn.Conv1d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm1d(cout)
        self.short = None
        if stride != 1 or cin != cout:
            self.short = nn.Sequential(nn.Conv1d(cin, cout, 1, stride, bias=False), nn.BatchNorm1d(cout))

    def forward(self, x):
        y = torch.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return torch.relu(y + (x if self.short is None else self.short(x)))


class ResAlignNet(nn.Module):
    def __init__(self, mean, std):
        super().__init__()
        self.register_buffer("mean", mean.view(1, 6, 1))
        self.register_buffer("std", std.view(1, 6, 1))
        self.stem = nn.Sequential(nn.Conv1d(6, 64, 7, 2, 3, bias=False), nn.BatchNorm1d(64), nn.ReLU(),
                                  nn.MaxPool1d(3, 2, 1))
        blocks, cin = [], 64
        for i, c in enumerate([64, 128, 256, 512]):
            for b in range(2):
                blocks.append(BasicBlock(cin, c, 2 if (b == 0 and i > 0) else 1))
                cin = c
        self.blocks = nn.Sequential(*blocks)
        self.fc = nn.Linear(512, 3)

    def forward(self, x):
        x = (x - self.mean) / self.std
        return self.fc(self.blocks(self.stem(x)).mean(2))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pack")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=12800)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    with h5py.File(args.pack, "r") as f:
        x = torch.from_numpy(f["inputs"][:])
        y = torch.from_numpy(f["targets/euler_deg"][:])
    mean, std = x.double().mean((0, 2)).float(), x.double().std((0, 2)).float()
    model = ResAlignNet(mean, std)
    n_params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-4)
    model.train()
    perm = torch.randperm(x.shape[0])[: args.samples]
    t0 = time.perf_counter()
    seen = 0
    for s in range(0, args.samples, args.batch):
        idx = perm[s : s + args.batch]
        xb, yb = x.index_select(0, idx), y.index_select(0, idx)
        loss = nn.functional.mse_loss(model(xb), yb)
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        opt.step()
        seen += idx.numel()
    dt = time.perf_counter() - t0
    print(json.dumps({"impl": "python", "batch": args.batch, "threads": args.threads, "samples": seen,
                      "seconds": dt, "samples_per_s": seen / dt, "parameters": n_params,
                      "torch": torch.__version__}))


if __name__ == "__main__":
    main()
