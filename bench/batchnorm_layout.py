#!/usr/bin/python3
"""BatchNorm1d forward + backward on ResAlignNet's shapes (W = 25), two layouts.

  /usr/bin/python3 bench/batchnorm_layout.py [--batch 256] [--threads 1,2] [--calls 50]

For each [C, L] that ResAlignNet's BatchNorm layers see at W = 25: the layer on
the [B, C, L] tensor as PyTorch gives it, and on the [B * L, C] rows that
dvlinit's `batch_norm_rows` (models/include/dvlinit/models/resalignnet.hpp)
gives it, with the same statistics. Prints the median time per call (ms) of
each and how many layers of the network have that shape. Same LibTorch as
dvlinit (Debian's python3-torch), so the same CPU kernels.
"""
import argparse
import statistics
import time

import torch

# (channels, length, layers of ResAlignNet with this shape) at W = 25, 4 stages of 2 blocks.
SHAPES = [(64, 13, 1), (64, 7, 4), (128, 4, 5), (256, 2, 5), (512, 1, 5)]


def per_call_ms(step, calls):
    for _ in range(5):
        step()
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--calls", type=int, default=50)
    a = ap.parse_args()
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, batch {a.batch}, median of {a.calls} calls (forward + backward)")
    print("| threads | [C, L] | layers | [B, C, L] ms | [B*L, C] rows ms | ratio |")
    print("|---|---|---|---|---|---|")
    for threads in (int(t) for t in a.threads.split(",")):
        torch.set_num_threads(threads)
        total = [0.0, 0.0]
        for c, length, layers in SHAPES:
            bn = torch.nn.BatchNorm1d(c)
            x = torch.randn(a.batch, c, length, requires_grad=True)
            g = torch.randn(a.batch, c, length)
            rows = x.detach().transpose(1, 2).reshape(-1, c).requires_grad_()
            g_rows = g.transpose(1, 2).reshape(-1, c)
            ncl = per_call_ms(lambda: bn(x).backward(g), a.calls)
            flat = per_call_ms(lambda: bn(rows).backward(g_rows), a.calls)
            total[0] += layers * ncl
            total[1] += layers * flat
            print(f"| {threads} | [{c}, {length}] | {layers} | {ncl:.3f} | {flat:.3f} | {ncl / flat:.1f} |")
        print(f"| {threads} | all 20 layers | 20 | {total[0]:.2f} | {total[1]:.2f} | {total[0] / total[1]:.1f} |")


if __name__ == "__main__":
    main()
