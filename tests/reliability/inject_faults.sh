#!/usr/bin/env bash
# Injects each fault of tests/reliability/faults/ into the training code or the estimator
# (pipeline/), one at a time, rebuilds what the test meant to catch it runs, and runs it: every one
# must fail on a check (a crash, a skip or a failed build is not a catch), on the check named in
# the table where it names one. Then it restores the code, rebuilds, and runs the same tests
# again: every one must pass.
#   tests/reliability/inject_faults.sh [BUILD_DIR] [RESULT_JSON]
# BUILD_DIR: a LibTorch build (default build/); RESULT_JSON: the figures (default: none written).
# ONLY=name[,name...] runs those faults alone. It edits train/src and pipeline/ in place (git
# apply) and refuses to start when they have changes of yours; an interrupted run restores the
# code on its way out. Takes about 35 min on 2 cores.
# Exit status: 0 when every fault was caught and every clean run passed, 1 otherwise, 2 on a
# usage, patch or build error.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$here/build}"
result="${2:-}"
faults="$here/tests/reliability/faults"
jobs="${JOBS:-$(nproc)}"

# name | test program | Catch2 test spec | section ("" for the whole test case) | the failed check
# must contain this ("": any failed check) | what the fault breaks
table=(
  "equivalence_world_twice|test_distributed|[equivalence]|||the gradient is averaged over the world size twice"
  "uneven_share_one_over_world|test_distributed|[uneven]|||each rank's gradient gets weight 1/world instead of its part of the batch"
  "sigstop_heartbeat_ignored|test_distributed|[faults]|a rank stopped by SIGSTOP||the heartbeat's verdict is ignored: a silent rank is not named"
  "sigstop_timeouts_x100|test_distributed|[faults]|a rank stopped by SIGSTOP||every wait (store, Gloo, shared memory) lasts 100 x --dist-timeout-s"
  "nan_not_shared|test_distributed|[faults]|a NaN loss on one rank||a rank's non-finite loss is not sent with the gradients"
  "load_failure_not_published|test_distributed|[faults]|a rank whose data fails to load||a rank's error is not published in the store"
  "port_taken_joined_as_client|test_distributed|[faults]|the master port already taken||rank 0 joins whatever listens on a taken port as a client"
  "eiv_off|test_install_posterior|[install_posterior]||mean|the errors-in-variables correction off: k attenuated by the DVL's noise"
  "network_counted_twice|test_install_posterior|[consistency]||mean_z2|the network's information added twice"
  "sigmas_halved|test_install_posterior|[consistency]||mean_z2|every sigma of the posterior halved"
  "sigmas_doubled|test_install_posterior|[consistency]||mean_z2|every sigma of the posterior doubled"
  "install_dropped|test_install_posterior|[install_posterior]|||the time offset and lever arm left out of the fit"
)
if [ -n "${ONLY:-}" ]; then
  kept=()
  for entry in "${table[@]}"; do [[ ",$ONLY," == *",${entry%%|*},"* ]] && kept+=("$entry"); done
  table=("${kept[@]}")
fi

cd "$here"
for p in test_distributed test_install_posterior; do
  [ -x "$build/bin/$p" ] || { echo "inject_faults: $build/bin/$p not found (build the LibTorch tree first)" >&2; exit 2; }
done
git diff --quiet -- train/src pipeline ||
  { echo "inject_faults: train/src or pipeline/ has uncommitted changes; commit or stash them first" >&2; exit 2; }

applied=""
restore() {
  if [ -n "$applied" ]; then
    git apply -R "$faults/$applied.patch" || echo "inject_faults: could not undo $applied" >&2
    applied=""
  fi
}
trap restore EXIT
trap 'restore; exit 130' INT TERM

# Builds what program runs (the training tools for test_distributed).
build_tools() {
  local targets=("$2")
  [ "$2" = test_distributed ] && targets=(train_resalign train_dcnet test_distributed)
  cmake --build "$build" --target "${targets[@]}" -j "$jobs" >"$work/build.log" 2>&1 ||
    { echo "inject_faults: build failed ($1); see $work/build.log" >&2; exit 2; }
}

# Runs one test; sets rc, seconds, and first (the first failed check's expression).
run_test() {
  local spec="$1" section="$2" log="$3" bin="$build/bin/$4" t0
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
  IFS='|' read -r name program spec section check what <<<"$entry"
  git apply --check "$faults/$name.patch" 2>/dev/null ||
    { echo "inject_faults: $name.patch no longer applies to train/src: update it" >&2; exit 2; }
  git apply "$faults/$name.patch"
  applied="$name"
  echo "inject_faults: $name: $what"
  build_tools "$name" "$program"
  run_test "$spec" "$section" "$work/$name.log" "$program"
  restore
  if [ "$rc" -ne 0 ] && [ -n "$first" ] && [[ "$first" == *"$check"* ]]; then
    verdict=caught
  else
    verdict=missed
    status=1
  fi
  printf '  %s %s in %.0f s%s\n' "$spec" "$verdict" "$seconds" "${first:+: $first}"
  rows+=("{\"fault\": \"$name\", \"breaks\": \"$what\", \"test\": \"$spec\", \"section\": \"$section\", \"exit_status\": $rc, \"seconds\": $seconds, \"verdict\": \"$verdict\", \"first_failed_check\": \"$first\"}")
done

echo "inject_faults: the code restored; the same tests must pass"
declare -A seen=() built=()
for entry in "${table[@]}"; do
  IFS='|' read -r name program spec section check what <<<"$entry"
  key="$program|$spec|$section"
  [ -z "${seen[$key]:-}" ] || continue
  seen[$key]=1
  [ -n "${built[$program]:-}" ] || { build_tools clean "$program"; built[$program]=1; }
  run_test "$spec" "$section" "$work/clean-${#seen[@]}.log" "$program"
  if [ "$rc" -eq 0 ]; then verdict=passed; else verdict=failed; status=1; fi
  printf '  %s %s %s in %.0f s\n' "$spec" "${section:+($section)}" "$verdict" "$seconds"
  rows+=("{\"fault\": null, \"test\": \"$spec\", \"section\": \"$section\", \"exit_status\": $rc, \"seconds\": $seconds, \"verdict\": \"$verdict\"}")
done

if [ -n "$result" ]; then
  {
    echo "{\"command\": \"tests/reliability/inject_faults.sh\", \"commit\": \"$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- train pipeline tests || echo " with uncommitted changes in train/, pipeline/ or tests/")\", \"date\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\", \"runs\": ["
    (IFS=,; echo "${rows[*]}" | sed 's/},{/},\n{/g')
    echo "]}"
  } | /usr/bin/python3 "$here/scripts/write_json.py" "$result" || exit 2
  echo "inject_faults: $result"
fi
echo "inject_faults: logs in $work"
exit "$status"
