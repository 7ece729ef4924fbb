#!/usr/bin/env bash
# Injects each fault of tests/reliability/faults/ into the training code, one at a time, rebuilds
# the training tools, and runs the test meant to catch it: every one must fail. Then it restores
# the code, rebuilds, and runs the same tests again: every one must pass.
#   tests/reliability/inject_faults.sh [BUILD_DIR] [RESULT_JSON]
# BUILD_DIR: a LibTorch build (default build/); RESULT_JSON: the figures (default: none written).
# It edits train/src in place (git apply) and refuses to start when train/src has changes of
# yours; an interrupted run restores the code on its way out. Takes about 20 min on 2 cores.
# Exit status: 0 when every fault was caught and every clean run passed, 1 otherwise, 2 on a
# usage, patch or build error.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$here/build}"
result="${2:-}"
faults="$here/tests/reliability/faults"
bin="$build/bin/test_distributed"
jobs="${JOBS:-$(nproc)}"

# name | Catch2 test spec | section ("" for the whole test case) | what the fault breaks
table=(
  "equivalence_world_twice|[equivalence]||the gradient is averaged over the world size twice"
  "uneven_share_one_over_world|[uneven]||each rank's gradient gets weight 1/world instead of its part of the batch"
  "sigstop_heartbeat_ignored|[faults]|a rank stopped by SIGSTOP|the heartbeat's verdict is ignored: a silent rank is not named"
  "sigstop_timeouts_x100|[faults]|a rank stopped by SIGSTOP|every wait (store, Gloo, shared memory) lasts 100 x --dist-timeout-s"
  "nan_not_shared|[faults]|a NaN loss on one rank|a rank's non-finite loss is not sent with the gradients"
  "load_failure_not_published|[faults]|a rank whose data fails to load|a rank's error is not published in the store"
  "port_taken_joined_as_client|[faults]|the master port already taken|rank 0 joins whatever listens on a taken port as a client"
)

cd "$here"
[ -x "$bin" ] || { echo "inject_faults: $bin not found (build the LibTorch tree first)" >&2; exit 2; }
git diff --quiet -- train/src ||
  { echo "inject_faults: train/src has uncommitted changes; commit or stash them first" >&2; exit 2; }

applied=""
restore() {
  if [ -n "$applied" ]; then
    git apply -R "$faults/$applied.patch" || echo "inject_faults: could not undo $applied" >&2
    applied=""
  fi
}
trap restore EXIT
trap 'restore; exit 130' INT TERM

build_tools() {
  cmake --build "$build" --target train_resalign train_dcnet -j "$jobs" >"$work/build.log" 2>&1 ||
    { echo "inject_faults: build failed ($1); see $work/build.log" >&2; exit 2; }
}

# Runs one test; sets rc, seconds, and first (the first failed check's expression).
run_test() {
  local spec="$1" section="$2" log="$3" t0
  t0=$(date +%s.%N)
  set +e
  if [ -n "$section" ]; then "$bin" "$spec" -c "$section" >"$log" 2>&1; else "$bin" "$spec" >"$log" 2>&1; fi
  rc=$?
  set -e
  seconds=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  first=$(grep -A1 -m1 -E "FAILED:$" "$log" | tail -1 | sed -e 's/^ *//' -e 's/\\/\\\\/g' -e 's/"/\\"/g' || true)
}

work="$(mktemp -d)"
rows=()
status=0
for entry in "${table[@]}"; do
  IFS='|' read -r name spec section what <<<"$entry"
  git apply --check "$faults/$name.patch" 2>/dev/null ||
    { echo "inject_faults: $name.patch no longer applies to train/src: update it" >&2; exit 2; }
  git apply "$faults/$name.patch"
  applied="$name"
  echo "inject_faults: $name: $what"
  build_tools "$name"
  run_test "$spec" "$section" "$work/$name.log"
  restore
  if [ "$rc" -ne 0 ]; then verdict=caught; else verdict=missed; status=1; fi
  printf '  %s %s in %.0f s%s\n' "$spec" "$verdict" "$seconds" "${first:+: $first}"
  rows+=("{\"fault\": \"$name\", \"breaks\": \"$what\", \"test\": \"$spec\", \"section\": \"$section\", \"exit_status\": $rc, \"seconds\": $seconds, \"verdict\": \"$verdict\", \"first_failed_check\": \"$first\"}")
done

echo "inject_faults: the code restored; the same tests must pass"
build_tools clean
declare -A seen=()
for entry in "${table[@]}"; do
  IFS='|' read -r name spec section what <<<"$entry"
  key="$spec|$section"
  [ -z "${seen[$key]:-}" ] || continue
  seen[$key]=1
  run_test "$spec" "$section" "$work/clean-${#seen[@]}.log"
  if [ "$rc" -eq 0 ]; then verdict=passed; else verdict=failed; status=1; fi
  printf '  %s %s %s in %.0f s\n' "$spec" "${section:+($section)}" "$verdict" "$seconds"
  rows+=("{\"fault\": null, \"test\": \"$spec\", \"section\": \"$section\", \"exit_status\": $rc, \"seconds\": $seconds, \"verdict\": \"$verdict\"}")
done

if [ -n "$result" ]; then
  {
    echo "{\"command\": \"tests/reliability/inject_faults.sh\", \"commit\": \"$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- train tests || echo " with uncommitted changes in train/ or tests/")\", \"date\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\", \"runs\": ["
    (IFS=,; echo "${rows[*]}" | sed 's/},{/},\n{/g')
    echo "]}"
  } | /usr/bin/python3 "$here/scripts/write_json.py" "$result" || exit 2
  echo "inject_faults: $result"
fi
echo "inject_faults: logs in $work"
exit "$status"
