#!/usr/bin/env bash
# Speed of dvlinit's ROS 2 log reader beside `cat`, in the same run, on a 1-hour MCAP (DVL at 4 Hz
# as TwistWithCovarianceStamped + odometry at 50 Hz, zstd chunks; ros2_log_bench write):
#   bench/log_read.sh [REPEATS]        (default 5)
# Each repetition times `cat FILE > /dev/null` and `ros2_log_bench read FILE` (process start,
# open, both topics decompressed, CRC-checked and decoded), the file in the page cache for both
# (a warm-up read first). Prints each run's MB/s (file bytes per second), the medians and
# their ratio (target: the reader at >= 25 % of cat's bytes per second).
# Environment: BUILD_DIR (default build-notorch, else build), FILE (default a temp file),
# COMPRESSION (zstd, the default, or none: the same log in uncompressed chunks).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
repeats="${1:-5}"
build="${BUILD_DIR:-}"
if [ -z "$build" ]; then
  for d in "$here/build-notorch" "$here/build"; do [ -x "$d/bin/ros2_log_bench" ] && build="$d" && break; done
fi
bin="${build:-$here/build}/bin/ros2_log_bench"
[ -x "$bin" ] || { echo "log_read: $bin missing; build the target ros2_log_bench" >&2; exit 2; }
compression="${COMPRESSION:-zstd}"
file="${FILE:-${TMPDIR:-/tmp}/dvlinit_bench_1h_$compression.mcap}"
[ -f "$file" ] || "$bin" write "$file" 1 "$compression"
bytes="$(stat -c %s "$file")"
cat "$file" > /dev/null && "$bin" read "$file" > /dev/null  # warm-up: the page cache

now() { date +%s%N; }
mbps() { echo "scale=1; $bytes * 1000 / $1" | bc; }  # bytes per ns * 1000 = MB/s
cats=() ours=()
for ((r = 1; r <= repeats; ++r)); do
  t0="$(now)"; cat "$file" > /dev/null; t1="$(now)"
  out="$("$bin" read "$file")"; t2="$(now)"
  cats+=("$((t1 - t0))"); ours+=("$((t2 - t1))")
  echo "run $r: cat $(mbps $((t1 - t0))) MB/s, reader $(mbps $((t2 - t1))) MB/s ($out)"
done
median() { printf '%s\n' "$@" | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
mc="$(median "${cats[@]}")"; mo="$(median "${ours[@]}")"
echo "file: $file, $(echo "scale=1; $bytes / 1000000" | bc) MB"
echo "median of $repeats: cat $(mbps "$mc") MB/s ($((mc / 1000000)) ms), reader $(mbps "$mo") MB/s ($((mo / 1000000)) ms)"
echo "reader / cat: $(echo "scale=1; 100 * $mc / $mo" | bc) %"
