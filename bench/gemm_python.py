#!/usr/bin/python3
"""The Python reference of bench_gemm: torch.mm on N x N float32 at each
thread count, a warm-up, then timed blocks of about 0.1 s; best and median
block in GFLOP/s (2 N^3 per call). One JSON line per thread count.

  /usr/bin/python3 bench/gemm_python.py --n 1024 --threads 1,2 --blocks 10
"""
import argparse
import json
import time

import torch


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--blocks", type=int, default=10)
    a = ap.parse_args()
    torch.manual_seed(1)
    x, y = torch.randn(a.n, a.n), torch.randn(a.n, a.n)
    c = torch.empty(a.n, a.n)
    flop = 2.0 * a.n ** 3
    for t in [int(v) for v in a.threads.split(",")]:
        torch.set_num_threads(t)
        t0, calls = time.perf_counter(), 0
        while time.perf_counter() - t0 < 0.2:
            torch.mm(x, y, out=c)
            calls += 1
        per_block = max(1, calls // 2)
        rates = []
        for _ in range(a.blocks):
            t0 = time.perf_counter()
            for _ in range(per_block):
                torch.mm(x, y, out=c)
            rates.append(flop * per_block / (time.perf_counter() - t0) / 1e9)
        rates.sort()
        print(json.dumps({"impl": "python", "n": a.n, "threads": torch.get_num_threads(),
                          "calls_per_block": per_block, "blocks": a.blocks, "gflops_best": rates[-1],
                          "gflops_median": rates[len(rates) // 2], "torch": torch.__version__}), flush=True)


if __name__ == "__main__":
    main()
