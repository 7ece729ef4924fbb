#!/usr/bin/env bash
# Builds one libFuzzer target (clang, ASan + UBSan, no LibTorch) and runs it for
# SECONDS on a scratch copy of its seed corpus and saved regressions.
#   scripts/fuzz.sh TARGET SECONDS      TARGET: csv | etc | pack | metadata | mcap | db3 | cdr
# The repository's corpus is only read: new inputs and crash files go to the
# scratch folder, which is printed at the end. Exit status: 0 when the run found
# nothing, 1 when it left a crash, leak, timeout or out-of-memory file, 2 on a
# usage or build error.
# Environment:
#   BUILD_DIR   build folder (default build-fuzz next to the sources)
#   FUZZ_WORK   scratch folder (default ${TMPDIR:-/tmp}/dvlinit-fuzz-TARGET; emptied first)
#   FUZZ_ARGS   extra libFuzzer flags, e.g. "-max_len=20000 -seed=1"
#   JOBS        build jobs (default nproc)
#   FUZZ_RESULT a file to copy the run's figures to (JSON; always in FUZZ_WORK/result.json)
# clang and libFuzzer come from Debian (clang, libclang-rt-14-dev); they are
# installed here when missing, not by setup.sh: CI replays the corpus with gcc
# (ctest -R fuzz_) and never fuzzes.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  echo "usage: scripts/fuzz.sh TARGET SECONDS   (TARGET: csv, etc, pack, metadata, mcap, db3, cdr)" >&2
  exit 2
}
[ $# -eq 2 ] || usage
target="${1#fuzz_}"
seconds="$2"
case "$target" in csv | etc | pack | metadata | mcap | db3 | cdr) ;; *) usage ;; esac
[[ "$seconds" =~ ^[1-9][0-9]*$ ]] || usage

build_dir="${BUILD_DIR:-$here/build-fuzz}"
work="${FUZZ_WORK:-${TMPDIR:-/tmp}/dvlinit-fuzz-$target}"
jobs="${JOBS:-$(nproc)}"

# clang with libFuzzer's runtime.
if ! command -v clang++ >/dev/null || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  echo "fuzz: installing clang and libFuzzer (clang, libclang-rt-14-dev)"
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq clang libclang-rt-14-dev
fi

# -O1 -g without NDEBUG: Eigen's and the library's assertions stay on.
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build_dir" -DDVLINIT_FUZZ=ON -DDVLINIT_WITH_TORCH=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" >/dev/null ||
    { echo "fuzz: configuring $build_dir failed (scripts/setup.sh installs the libraries)" >&2; exit 2; }
fi
cmake --build "$build_dir" --target "fuzz_$target" -j "$jobs" >/dev/null ||
  { echo "fuzz: building fuzz_$target failed; rerun: cmake --build $build_dir --target fuzz_$target" >&2; exit 2; }
bin="$build_dir/bin/fuzz_$target"

# Scratch copy of the seeds: libFuzzer adds new inputs to its first corpus folder.
rm -rf "$work"
mkdir -p "$work/corpus" "$work/artifacts"
for d in "$here/tests/fuzz/corpus/$target" "$here/tests/fuzz/regressions/$target"; do
  [ -d "$d" ] || continue
  find "$d" -maxdepth 1 -type f ! -name 'README*' -exec cp {} "$work/corpus/" \;
done
chmod -R u+w "$work"
seeds="$(find "$work/corpus" -type f | wc -l)"
echo "fuzz: fuzz_$target for ${seconds} s on $seeds seeds; scratch folder $work"

# libFuzzer stops at the first finding and writes it to artifacts/.
# allocator_may_return_null: an impossible malloc returns NULL as glibc's does
# (libhdf5 asks for sizes read from a damaged file and handles NULL); in our
# code that is still a finding (an escaped std::bad_alloc). lsan.supp: leaks of
# libhdf5's own error paths.
set +e
(cd "$work" &&
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:allocator_may_return_null=1}" \
  LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$here/tests/fuzz/lsan.supp:print_suppressions=0}" \
  UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
    "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$work/artifacts/" ${FUZZ_ARGS:-} "$work/corpus" 2>&1) | tee "$work/fuzz.log"
rc="${PIPESTATUS[0]}"
set -e

execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/fuzz.log" | grep -o '[0-9]*$' | tail -1 || true)"
last="$(grep -E '^#[0-9]+' "$work/fuzz.log" | grep 'cov:' | tail -1 || true)"
[ -n "$execs" ] || execs="$(sed -n 's/^#\([0-9]*\).*/\1/p' <<<"$last")"  # -fork=N prints no final stats
cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")"
ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")"
corpus_n="$(find "$work/corpus" -type f | wc -l)"
mapfile -t found < <(find "$work/artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'slow-unit-*' \) | sort)
echo
echo "fuzz: fuzz_$target: ${execs:-?} executions in ${seconds} s, cov ${cov:-?}, ft ${ft:-?}, corpus $seeds -> $corpus_n inputs (new ones in $work/corpus)"
bad=0
findings=0
for f in "${found[@]}"; do
  case "$(basename "$f")" in slow-unit-*) echo "fuzz: slow input (not a failure): $f" ;; *) echo "fuzz: FINDING: $f"; bad=1; findings=$((findings + 1)) ;; esac
done
# The same figures as JSON (docs/results/reliability/fuzz_*.json hold campaigns of such runs):
# $work/result.json, and FUZZ_RESULT=FILE copies it there.
fuzz_args="${FUZZ_ARGS:-}"
fuzz_args="${fuzz_args//\\/\\\\}"
fuzz_args="${fuzz_args//\"/\\\"}"
printf '{\n "command": "scripts/fuzz.sh %s %s",\n "fuzz_args": "%s",\n "target": "%s",\n "executions": %s,\n "seconds": %s,\n "cov": %s,\n "ft": %s,\n "seeds": %s,\n "corpus_end": %s,\n "findings": %s,\n "exit_status": %s\n}\n' \
  "$target" "$seconds" "$fuzz_args" "$target" "${execs:-null}" "$seconds" "${cov:-null}" "${ft:-null}" "$seeds" "$corpus_n" \
  "$findings" "$rc" > "$work/result.json"
[ -z "${FUZZ_RESULT:-}" ] || cp "$work/result.json" "$FUZZ_RESULT"
if [ "$bad" = 1 ] || { [ "$rc" -ne 0 ] && [ "${#found[@]}" -eq 0 ]; }; then
  [ "$bad" = 1 ] || echo "fuzz: fuzz_$target exited with status $rc (see $work/fuzz.log)"
  echo "fuzz: replay one with $bin FILE; a fixed one goes to tests/fuzz/regressions/$target/"
  exit 1
fi
echo "fuzz: no finding"
