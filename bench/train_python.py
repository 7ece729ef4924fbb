#!/usr/bin/python3
"""The Python PyTorch reference for dvlinit's training figures (Debian's
python3-torch: the same LibTorch version as dvlinit links).

The two networks are written here as a Python user would write them, with the
architecture of models/src/resalignnet.cpp and models/src/dcnet.cpp, and trained
as train/src/trainer.cpp and train/src/tasks.cpp train them: split by trajectory
(trajectory 6 held out), per-channel input normalisation from the training
split, Adam (lr 1e-3, weight decay 1e-4), MSE loss, global L2 gradient
clipping at 5, loss.item() every step.

Two modes (one JSON line on stdout each):

  # throughput: the pack read into memory with h5py, shuffled, index_select
  # batches; times the training loop only (as dvlinit's train_samples_per_s)
  /usr/bin/python3 bench/train_python.py PACK.h5 --model resalign --batch 64 --threads 2 --samples 6400

  # one epoch as a Python user runs it: h5py -> TensorDataset -> DataLoader
  # (shuffled, num_workers 0), then validation, checkpoint and TorchScript
  # export; time the whole process from outside (scripts/bench.sh does)
  /usr/bin/python3 bench/train_python.py PACK.h5 --model dcnet --epoch --fraction 1.0 --out DIR

--model resalign takes a pack from configs/pack_resalign.toml, --model dcnet one
from configs/pack_dcnet.toml.
"""
import argparse
import json
import os
import time

import torch
from torch import nn
import torch.nn.functional as F


# ----------------------------------------------------------------------------
# The networks (same layers, shapes, defaults as models/include/dvlinit/models).

class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv1d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm1d(cout)
        self.conv2 = nn.Conv1d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm1d(cout)
        self.has_proj = stride != 1 or cin != cout
        # Identity when there is no projection, so that the module scripts.
        self.short = (nn.Sequential(nn.Conv1d(cin, cout, 1, stride, bias=False), nn.BatchNorm1d(cout))
                      if self.has_proj else nn.Identity())

    def forward(self, x):
        y = torch.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return torch.relu(y + self.short(x))


def prealign(x):
    """Q0 [B, 3, 3]: the minimal rotation carrying the window's mean DVL direction onto the mean
    reference direction (models/include/dvlinit/models/prealign.hpp)."""
    a = x[:, 3:6].mean(2)
    b = x[:, 0:3].mean(2)
    a = a / ((a * a).sum(1, keepdim=True).sqrt() + 1e-12)
    b = b / ((b * b).sum(1, keepdim=True).sqrt() + 1e-12)
    v = torch.cross(a, b, dim=1)
    c = (a * b).sum(1)
    z = torch.zeros_like(c)
    k = torch.stack([z, -v[:, 2], v[:, 1], v[:, 2], z, -v[:, 0], -v[:, 1], v[:, 0], z], 1).view(-1, 3, 3)
    return torch.eye(3).unsqueeze(0) + k + k @ k / (1.0 + c).clamp_min(1e-6).view(-1, 1, 1)


def compose(e, q):
    """[phi, theta, psi] (deg) of R(e) q, R = R_z(psi) R_y(theta) R_x(phi)."""
    cf, sf = torch.cos(torch.deg2rad(e[:, 0])), torch.sin(torch.deg2rad(e[:, 0]))
    ct, st = torch.cos(torch.deg2rad(e[:, 1])), torch.sin(torch.deg2rad(e[:, 1]))
    cp, sp = torch.cos(torch.deg2rad(e[:, 2])), torch.sin(torch.deg2rad(e[:, 2]))
    m = torch.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf, sp * ct, sp * st * sf + cp * cf,
                     sp * st * cf - cp * sf, -st, ct * sf, ct * cf], 1).view(-1, 3, 3)
    t = m @ q
    pitch = torch.atan2((-t[:, 2, 0]).clamp(-1, 1), torch.hypot(t[:, 2, 1], t[:, 2, 2]))
    roll = torch.atan2(t[:, 2, 1], t[:, 2, 2])
    cr, sr = torch.cos(roll), torch.sin(roll)
    yaw = torch.atan2(t[:, 0, 2] * sr - t[:, 0, 1] * cr, t[:, 1, 1] * cr - t[:, 1, 2] * sr)
    return torch.rad2deg(torch.stack([roll, pitch, yaw], 1))


class ResAlignNet(nn.Module):
    """1D ResNet-18: stem conv 7/2 + BN + ReLU + max pool 3/2, stages of 2
    BasicBlocks at 64, 128, 256, 512 channels, global average pool, FC to 3.
    With prealign: the DVL rotated by Q0 first, the angles read as R(e) Q0."""

    def __init__(self, mean=None, std=None, base: int = 64, blocks=(2, 2, 2, 2), prealign: bool = False,
                 outputs: int = 3):
        super().__init__()
        self.prealign = prealign
        self.register_buffer("input_mean", (torch.zeros(6) if mean is None else mean).view(1, 6, 1).float())
        self.register_buffer("input_std", (torch.ones(6) if std is None else std).view(1, 6, 1).float())
        self.stem = nn.Sequential(nn.Conv1d(6, base, 7, 2, 3, bias=False), nn.BatchNorm1d(base), nn.ReLU(),
                                  nn.MaxPool1d(3, 2, 1))
        layers, cin = [], base
        for s, n in enumerate(blocks):
            c = base << s
            for b in range(n):
                layers.append(BasicBlock(cin, c, 2 if (b == 0 and s > 0) else 1))
                cin = c
        self.blocks = nn.Sequential(*layers)
        self.fc = nn.Linear(cin, outputs)  # 6 with a 1-sigma head (arch.uncertainty): the angles first

    def angles(self, x):
        x = (x - self.input_mean) / self.input_std
        return self.fc(self.blocks(self.stem(x)).mean(2))[:, 0:3]

    def forward(self, x):
        if self.prealign:
            q = prealign(x)
            return compose(self.angles(torch.cat([x[:, 0:3], q @ x[:, 3:6]], 1)), q)
        return self.angles(x)


class DCNet(nn.Module):
    """Head 1: Conv1d on the difference u - v_b_ref (3 -> 32, k 3, dilation 3;
    32 -> 32, k 3); head 2: Conv2d on the normalised [1, 6, W] image (height 2
    dilated by 3 pairs each reference axis with its DVL axis, then 1 x 3, 16
    channels); leaky ReLU 0.05; FC 128-256-128-6 with dropout; outputs scaled by
    k_scale (k) and b_scale (b)."""

    def __init__(self, w: int = 25, mean=None, std=None, diff_std=None, dropout: float = 0.3,
                 k_scale: float = 0.01, b_scale: float = 0.01, slope: float = 0.05, outputs: int = 6):
        super().__init__()
        self.slope = slope
        self.register_buffer("input_mean", (torch.zeros(6) if mean is None else mean).view(1, 6, 1).float())
        self.register_buffer("input_std", (torch.ones(6) if std is None else std).view(1, 6, 1).float())
        self.register_buffer("diff_std", (torch.ones(3) if diff_std is None else diff_std).view(1, 3, 1).float())
        self.register_buffer("output_scale", torch.tensor([[k_scale] * 3 + [b_scale] * 3], dtype=torch.float32))
        self.head1 = nn.ModuleList([nn.Conv1d(3, 32, 3, dilation=3), nn.Conv1d(32, 32, 3)])
        self.head2 = nn.ModuleList([nn.Conv2d(1, 16, (2, 3), dilation=(3, 1)), nn.Conv2d(16, 16, (1, 3)),
                                    nn.Conv2d(16, 16, (1, 3))])
        feats = 32 * (w - 2 * 3 - 2) + 16 * 3 * (w - 3 * 2)
        self.hidden = nn.ModuleList([nn.Linear(feats, 128), nn.Linear(128, 256), nn.Linear(256, 128)])
        self.out = nn.Linear(128, outputs)  # 12 with a 1-sigma head: the terms first
        self.dropout = nn.Dropout(dropout)

    def forward(self, x):
        xn = (x - self.input_mean) / self.input_std
        h1 = (x[:, 3:6] - x[:, 0:3]) / self.diff_std
        for c in self.head1:
            h1 = F.leaky_relu(c(h1), self.slope)
        h2 = xn.unsqueeze(1)
        for c in self.head2:
            h2 = F.leaky_relu(c(h2), self.slope)
        y = torch.cat([h1.flatten(1), h2.flatten(1)], 1)
        for l in self.hidden:
            y = self.dropout(F.leaky_relu(l(y), self.slope))
        return self.out(y)[:, 0:6] * self.output_scale


def dcnet_loss(terms, x):
    """MSE of the calibrated velocity (1 + k) .* u + b against v_b_ref (PROTOCOL section 4)."""
    v_hat = (1.0 + terms[:, 0:3].unsqueeze(2)) * x[:, 3:6] + terms[:, 3:6].unsqueeze(2)
    return (v_hat - x[:, 0:3]).pow(2).mean()


# ----------------------------------------------------------------------------
# Data and the training step (as train/src/tasks.cpp and trainer.cpp).

def read_pack(path, model):
    import h5py
    with h5py.File(path, "r") as f:
        x = torch.from_numpy(f["inputs"][:])
        y = torch.from_numpy(f["targets/euler_deg"][:]) if model == "resalign" else None
        traj = torch.from_numpy(f["meta/trajectory"][:])
    return x, y, traj


def split(x, y, traj, val=(6,)):
    is_val = torch.zeros(traj.shape[0], dtype=torch.bool)
    for v in val:
        is_val |= traj == v
    tr, va = (~is_val).nonzero().squeeze(1), is_val.nonzero().squeeze(1)
    pick = lambda t, i: None if t is None else t.index_select(0, i)
    return (x.index_select(0, tr), pick(y, tr)), (x.index_select(0, va), pick(y, va))


def build(model, x_train, window, prealign_inputs=False):
    xd = x_train.double()
    if model == "resalign" and prealign_inputs:  # the statistics of what the stem sees
        with torch.no_grad():
            xd = torch.cat([x_train[:, 0:3], prealign(x_train) @ x_train[:, 3:6]], 1).double()
    mean, std = xd.mean((0, 2)).float(), xd.std((0, 2)).clamp_min(1e-6).float()
    torch.manual_seed(1)
    if model == "resalign":
        return ResAlignNet(mean, std, prealign=prealign_inputs)
    diff = (xd[:, 3:6] - xd[:, 0:3]).std((0, 2)).clamp_min(1e-6).float()
    return DCNet(window, mean, std, diff)


def loss_of(model, net, xb, yb):
    out = net(xb)
    return F.mse_loss(out, yb) if model == "resalign" else dcnet_loss(out, xb)


def step(model, net, opt, xb, yb, clip=5.0):
    loss = loss_of(model, net, xb, yb)
    lv = loss.item()
    opt.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(net.parameters(), clip)
    opt.step()
    return lv


def throughput(a):
    x, y, traj = read_pack(a.pack, a.model)
    (xt, yt), _ = split(x, y, traj)
    net = build(a.model, xt, x.shape[2], a.prealign)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    net.train()
    n = min(a.samples, xt.shape[0])
    rates = []
    for _ in range(a.passes):  # as train_resalign's epochs: pass 1 is cold, later ones warm
        t0 = time.perf_counter()
        perm = torch.randperm(xt.shape[0])[:n]
        seen, loss_sum = 0, 0.0
        for s in range(0, n, a.batch):
            idx = perm[s:s + a.batch]
            xb = xt.index_select(0, idx)
            yb = None if yt is None else yt.index_select(0, idx)
            loss_sum += step(a.model, net, opt, xb, yb) * idx.numel()
            seen += idx.numel()
        dt = time.perf_counter() - t0
        rates.append(seen / dt)
    return {"impl": "python", "mode": "throughput", "model": a.model, "batch": a.batch, "threads": a.threads,
            "samples": seen, "seconds": dt, "samples_per_s": rates[0], "steady_samples_per_s": rates[-1],
            "passes": a.passes, "train_loss": loss_sum / seen,
            "parameters": sum(p.numel() for p in net.parameters()), "torch": torch.__version__}


def epoch(a):
    from torch.utils.data import DataLoader, SubsetRandomSampler, TensorDataset
    t = {"start": time.perf_counter()}
    x, y, traj = read_pack(a.pack, a.model)
    (xt, yt), (xv, yv) = split(x, y, traj)
    del x, y, traj
    net = build(a.model, xt, xt.shape[2], a.prealign)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    per_epoch = max(1, round(a.fraction * xt.shape[0]))
    train_ds = TensorDataset(xt) if yt is None else TensorDataset(xt, yt)
    sampler = SubsetRandomSampler(torch.randperm(xt.shape[0])[:per_epoch].tolist())
    loader = DataLoader(train_ds, batch_size=a.batch, sampler=sampler, num_workers=0)
    t["loaded"] = time.perf_counter()
    net.train()
    seen, loss_sum = 0, 0.0
    for batch in loader:
        xb, yb = batch[0], (batch[1] if len(batch) > 1 else None)
        loss_sum += step(a.model, net, opt, xb, yb) * xb.shape[0]
        seen += xb.shape[0]
    t["trained"] = time.perf_counter()
    net.eval()
    val_sum = 0.0
    val_ds = TensorDataset(xv) if yv is None else TensorDataset(xv, yv)
    with torch.no_grad():
        for batch in DataLoader(val_ds, batch_size=1024, shuffle=False):
            xb, yb = batch[0], (batch[1] if len(batch) > 1 else None)
            val_sum += loss_of(a.model, net, xb, yb).item() * xb.shape[0]
    t["validated"] = time.perf_counter()
    os.makedirs(a.out, exist_ok=True)
    torch.save({"model": net.state_dict(), "optimizer": opt.state_dict(), "epoch": 1},
               os.path.join(a.out, "checkpoint.pt"))
    torch.save(net.state_dict(), os.path.join(a.out, "best.pt"))
    torch.jit.script(net).save(os.path.join(a.out, a.model + ".pt"))
    t["saved"] = time.perf_counter()
    return {"impl": "python", "mode": "epoch", "model": a.model, "batch": a.batch, "threads": a.threads,
            "train_windows": int(xt.shape[0]), "val_windows": int(xv.shape[0]), "samples": seen,
            "train_loss": loss_sum / seen, "val_loss": val_sum / xv.shape[0],
            "load_s": t["loaded"] - t["start"], "train_s": t["trained"] - t["loaded"],
            "val_s": t["validated"] - t["trained"], "save_s": t["saved"] - t["validated"],
            "samples_per_s": seen / (t["trained"] - t["loaded"]), "torch": torch.__version__}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pack")
    ap.add_argument("--model", choices=["resalign", "dcnet"], default="resalign")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--prealign", action="store_true", help="ResAlignNet with the prealign layer (arch.prealign)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=6400, help="throughput mode: training windows to time")
    ap.add_argument("--passes", type=int, default=1,
                    help="throughput mode: passes of --samples windows; samples_per_s is the first (cold), "
                         "steady_samples_per_s the last")
    ap.add_argument("--epoch", action="store_true", help="one whole epoch through a DataLoader, then save")
    ap.add_argument("--fraction", type=float, default=1.0, help="epoch mode: fraction of the training windows")
    ap.add_argument("--out", default="runs/train_python", help="epoch mode: folder for checkpoint and export")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    print(json.dumps(epoch(a) if a.epoch else throughput(a)), flush=True)


if __name__ == "__main__":
    main()
