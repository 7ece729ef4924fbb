#!/usr/bin/env bash
# Single-window latency of the whole neural pipeline (batch 1, 1 thread) and
# batch-256 throughput: dvlinit's TorchScript (bench_latency) against eager
# Python PyTorch (bench/latency_python.py), interleaved 3 times; prints the
# median of each and latency_ratio_vs_python (> 1: dvlinit is faster).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BUILD_DIR:-$here/build}/bin"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for i in 1 2 3; do
  "$bin/bench_latency" "$here/models/pretrained" 1000 1 >> "$tmp/cpp.jsonl"
  /usr/bin/python3 "$here/bench/latency_python.py" --calls 1000 --threads 1 >> "$tmp/py.jsonl"
done
/usr/bin/python3 - "$tmp/cpp.jsonl" "$tmp/py.jsonl" <<'PY'
import json, statistics, sys
c = [json.loads(l) for l in open(sys.argv[1])]
p = [json.loads(l) for l in open(sys.argv[2])]
m = lambda rows, k: statistics.median(r[k] for r in rows)
print(json.dumps({"dvlinit_median_us": m(c, "median_us"), "python_median_us": m(p, "median_us"),
                  "dvlinit_p99_us": m(c, "p99_us"), "python_p99_us": m(p, "p99_us"),
                  "latency_ratio_vs_python": m(p, "median_us") / m(c, "median_us"),
                  "dvlinit_batch256_windows_per_s": m(c, "batch256_windows_per_s"),
                  "python_batch256_windows_per_s": m(p, "batch256_windows_per_s")}))
PY
