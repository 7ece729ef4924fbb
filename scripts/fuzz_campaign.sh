#!/usr/bin/env bash
# A fuzzing campaign: scripts/fuzz.sh on each TARGET for SECONDS, PAIR targets at a time side by
# side (one core each; default 2), then one JSON of every run's figures.
#   scripts/fuzz_campaign.sh SECONDS OUT.json TARGET...     e.g. 1800 docs/results/reliability/fuzz_DATE.json mcap cdr
# Every run gets FUZZ_ARGS (default: keep going after a finding, -fork=1, seed 61) and its own
# scratch folder (${TMPDIR:-/tmp}/dvlinit-fuzz-TARGET, kept for the findings). The JSON records
# the commit, the start and end of each pair and the load average before and after it, so whether
# the machine was quiet can be read from it. OUT is written to a temporary file and renamed.
# Exit status: 0 when no run found anything, 1 when one did, 2 on a usage or build error.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ $# -ge 3 ] || { echo "usage: scripts/fuzz_campaign.sh SECONDS OUT.json TARGET..." >&2; exit 2; }
seconds="$1"
out="$2"
shift 2
pair="${PAIR:-2}"
export FUZZ_ARGS="${FUZZ_ARGS:--fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 -seed=61}"
export JOBS=1
tmp="$(mktemp -d)"
commit="$(git -C "$here" rev-parse --short HEAD)$(git -C "$here" diff --quiet HEAD || echo " with uncommitted changes")"
# Build every target first, so that no build runs beside a fuzzer.
for t in "$@"; do
  "$here/scripts/fuzz.sh" "$t" 1 >"$tmp/build-$t.log" 2>&1 || [ $? -eq 1 ] ||
    { echo "fuzz_campaign: $t did not build or start; see $tmp/build-$t.log" >&2; exit 2; }
done
load() { cut -d' ' -f1 /proc/loadavg; }
groups=()
status=0
targets=("$@")
for ((i = 0; i < ${#targets[@]}; i += pair)); do
  group=("${targets[@]:i:pair}")
  start="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
  load0="$(load)"
  echo "fuzz_campaign: ${group[*]} for $seconds s each, from $start (load $load0)"
  pids=()
  for t in "${group[@]}"; do
    FUZZ_RESULT="$tmp/$t.json" "$here/scripts/fuzz.sh" "$t" "$seconds" >"$tmp/$t.log" 2>&1 &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p" || { rc=$?; [ "$rc" -eq 1 ] && status=1 || status=2; }; done
  names=""
  for t in "${group[@]}"; do names+="${names:+, }\"$t\""; tail -1 "$tmp/$t.log"; done
  groups+=("{\"targets\": [$names], \"start\": \"$start\", \"end\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\", \"load1_before\": $load0, \"load1_after\": $(load)}")
done
runs=""
for t in "${targets[@]}"; do
  [ -f "$tmp/$t.json" ] || { echo "fuzz_campaign: $t wrote no result; see $tmp/$t.log" >&2; status=2; continue; }
  runs+="${runs:+,
}$(cat "$tmp/$t.json")"
done
{
  echo "{\"command\": \"scripts/fuzz_campaign.sh $seconds OUT $*\", \"fuzz_args\": \"$FUZZ_ARGS\", \"commit\": \"$commit\", \"side_by_side\": $pair,"
  (IFS=,; echo "\"groups\": [${groups[*]}],")
  echo "\"runs\": [$runs]}"
} | /usr/bin/python3 "$here/scripts/write_json.py" "$out" || exit 2
echo "fuzz_campaign: $out (logs in $tmp)"
exit "$status"
