#!/usr/bin/env bash
# Kill test of the tools that write outputs ("no data lost"): dvl_pack,
# dvl_infer and dvl_benchmark are killed with SIGKILL at random (seeded)
# moments while they work. After each kill their output folder must be exactly
# as before (the previous results, byte for byte, and no other file) or, when
# the kill came after the outputs were published, exactly the complete result
# of an uninterrupted run; into an empty folder a killed run must leave nothing.
#  kill_outputs.sh BIN_DIR SOURCE_DIR [KILLS_PER_TOOL=3] [SEED=7]
set -euo pipefail
bin="$1"
src="$2"
kills="${3:-3}"
RANDOM="${4:-7}"
work="$(mktemp -d)"
trap 'kill -9 $(jobs -p) 2> /dev/null || true; rm -rf "$work"' EXIT

# 24 simulated 400 s logs (ids 1-24; 2 and 7-10 are allowed for dvl_infer and dvl_benchmark).
for id in $(seq 1 24); do
  scen=(straight lawnmower long_turn square dive_and_turn)
  "$bin/dvl_simulate" --scenario "${scen[$((id % 5))]}" --id "$id" --seed "$id" --out "$work/data" 2> /dev/null
done

snapshot() {  # names and sha256 of every file under a folder (hidden ones too)
  (cd "$1" && find . -type f -print0 | sort -z | xargs -0 -r sha256sum)
}

# The command of each tool into the array cmd: $2 = seed (a different seed
# gives different outputs), $3 = output folder.
command_of() {
  case "$1" in
    pack) cmd=("$bin/dvl_pack" --config "$src/configs/pack_resalign.toml" --data "$work/data"
               --trajectories 1,3,4,5,6,11-20 --draws-per-trajectory 12 --seed "$2" --out "$3/pack.h5") ;;
    infer) cmd=("$bin/dvl_infer" --method neural --data "$work/data" --calib 7 --apply "$(seq -s, 1 24)" --calib-start-s "$2"
                --out "$3") ;;
    bench) cmd=("$bin/dvl_benchmark" --data "$work/data" --calib 7 --eval 2,8,9,10,11-24 --repeats 3 --seed "$2"
                --sweep-window-s 25,50 --quiet --out "$3") ;;
  esac
}

# Like snapshot, with the folder's own path replaced in the contents (reports
# and estimate.json name their outputs), to compare results written elsewhere.
snapshot_relative() {
  (cd "$1" && find . -type f | sort | while read -r f; do
    echo "$(sed "s|$1|@OUT@|g" "$f" | sha256sum | cut -d' ' -f1)  $f"
  done)
}
# The complete result of an uninterrupted run with a seed (computed once).
reference_of() {  # reference_of TOOL SEED
  local dir="$work/reference/$1_$2"
  if [ ! -d "$dir" ]; then
    mkdir -p "$dir"
    command_of "$1" "$2" "$dir"
    "${cmd[@]}" 2> /dev/null
  fi
  snapshot_relative "$dir"
}

failures=0
total=0
for tool in pack infer bench; do
  # Duration of one run, and the previous results a killed run must not touch.
  mkdir -p "$work/$tool"
  start=$(date +%s.%N)
  command_of "$tool" 1 "$work/$tool"
  if ! "${cmd[@]}" 2> "$work/$tool.log"; then
    echo "FAIL $tool: the uninterrupted run failed:"
    tail -5 "$work/$tool.log"
    exit 1
  fi
  duration=$(echo "$(date +%s.%N) - $start" | bc)
  before="$(snapshot "$work/$tool")"
  for k in $(seq 1 "$kills"); do
    for target in "$work/$tool" "$work/${tool}_empty$k"; do
      r=$((RANDOM % 1000))
      delay=$(echo "scale=3; $duration * (0.1 + 0.8 * $r / 1000)" | bc)
      mkdir -p "$target"
      # A run that finishes before its kill is not a trial: again with half the delay.
      for attempt in 1 2 3 4; do
        expect="$(snapshot "$target")"
        command_of "$tool" $((k + 1)) "$target"
        "${cmd[@]}" 2> /dev/null &
        pid=$!
        sleep "$delay"
        kill -9 "$pid" 2> /dev/null || true
        set +e
        { wait "$pid"; } 2> /dev/null  # no "Killed" line from bash
        rc=$?
        set -e
        [ "$rc" = 0 ] || break
        [ "$target" = "$work/$tool" ] && before="$(snapshot "$target")"  # it finished: new previous results
        rm -rf "$work/${tool}_empty$k" && mkdir -p "$work/${tool}_empty$k"
        delay=$(echo "scale=3; $delay / 2" | bc)
      done
      total=$((total + 1))
      after="$(snapshot "$target")"
      what="$tool killed at ${delay} s of ${duration} s into $( [ "$target" = "$work/$tool" ] && echo "the previous results" || echo "an empty folder")"
      if [ "$rc" != 137 ]; then
        echo "FAIL $what: the run ended before the kill (exit $rc)"
        failures=$((failures + 1))
      elif [ "$after" != "$expect" ] && [ "$(snapshot_relative "$target")" = "$(reference_of "$tool" $((k + 1)))" ]; then
        # Killed after its outputs were published (while exiting): the complete new result.
        echo "ok   $what: killed after publishing; the folder holds the complete new result"
        [ "$target" = "$work/$tool" ] && before="$after"
      elif [ "$after" != "$expect" ]; then
        echo "FAIL $what: the folder changed (neither the previous result nor the complete new one)"
        diff <(echo "$expect") <(echo "$after") || true
        failures=$((failures + 1))
      else
        echo "ok   $what: folder unchanged ($(echo -n "$expect" | grep -c . || true) files)"
      fi
    done
  done
  [ "$(snapshot "$work/$tool")" = "$before" ] || { echo "FAIL $tool: previous results changed"; failures=$((failures + 1)); }
done
echo "no partial output in $((total - failures)) of $total kills"
[ "$failures" = 0 ]
