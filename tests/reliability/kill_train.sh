#!/usr/bin/env bash
# Kill test of train_resalign ("no data lost"):
#  1. an uninterrupted reference run (1 thread);
#  2. N trials, each killed with SIGKILL at a random (seeded) moment, then
#     --resume until it finishes: the exported (best) model and the weights of
#     the last epoch (checkpoint.pt) must equal the reference bit for bit (the
#     best epoch may come before the kill; the last one always follows it);
#  3. SIGTERM and SIGINT at a random moment: exit 128 + signal with a saved
#     checkpoint, then --resume finishes with the same model.
#  kill_train.sh BIN_DIR SOURCE_DIR [TRIALS=5] [SEED=2026]
# Prints one line per trial and "recovered K of N"; non-zero exit on any failure.
set -euo pipefail
bin="$1"
src="$2"
trials="${3:-5}"
RANDOM="${4:-2026}"  # seeds bash's generator: the same kill points every run
py=/usr/bin/python3
work="$(mktemp -d)"
trap 'kill -9 $(jobs -p) 2>/dev/null || true; [ -n "${KEEP_WORK:-}" ] || rm -rf "$work"' EXIT

# A small pack from two simulated turning trajectories (no A-KIT needed).
"$bin/dvl_simulate" --scenario lawnmower --id 1 --duration-s 300 --seed 1 --out "$work/data" 2> /dev/null
"$bin/dvl_simulate" --scenario square --id 3 --duration-s 300 --seed 3 --out "$work/data" 2> /dev/null
"$bin/dvl_pack" --config "$src/configs/pack_resalign.toml" --data "$work/data" --trajectories 1,3 \
  --draws-per-trajectory 16 --stride-s 5 --out "$work/pack.h5" 2> /dev/null
# Every run: the same settings, 1 thread; `train OUT [flags]`.
train_args=(--config "$src/configs/train_resalign.toml" --data "$work/pack.h5" --arch-base-channels 8 --epochs 6
  --batch-size 8 --max-epoch-fraction 1 --patience 10 --val-trajectories 3 --threads 1 --seed 11)
train() {
  local out="$1"
  shift
  "$bin/train_resalign" "${train_args[@]}" --out "$out" "$@"
}

start=$(date +%s.%N)
train "$work/ref" 2> "$work/ref.log"
duration=$(echo "$(date +%s.%N) - $start" | bc)
echo "reference run: ${duration} s"

same_run() {  # same_run REF DIR: the exported (best) model and the last epoch's weights, bit for bit
  "$py" - "$1" "$2" <<'PY'
import sys, torch
def tensors(m, prefix=""):
    d = dict(m.named_parameters())
    d.update(m.named_buffers())
    return {k: v for k, v in d.items() if k.startswith(prefix)}
for f, prefix, what in (("resalignnet.pt", "", "exported model"), ("checkpoint.pt", "model.", "last epoch's weights")):
    a, b = (tensors(torch.jit.load(f"{d}/{f}"), prefix) for d in sys.argv[1:3])
    assert a and a.keys() == b.keys(), f"{what}: different tensors"
    bad = [k for k in a if not torch.equal(a[k], b[k])]
    if bad:
        worst = max((a[k] - b[k]).abs().max().item() for k in bad)
        sys.exit(f"{what}: {len(bad)} of {len(a)} tensors differ (max abs difference {worst:.3g})")
PY
}

# A random moment inside the run (10 % .. 90 % of the reference duration).
# $RANDOM is read here, in the main shell, so that the seeded sequence advances.
next_delay() {
  local r=$((RANDOM % 1000))
  delay=$(echo "scale=3; $duration * (0.1 + 0.8 * $r / 1000)" | bc)
}

run_killed() {  # run_killed DIR SIGNAL DELAY: starts a run, sends SIGNAL after DELAY seconds
  local dir="$1" sig="$2" delay="$3"
  # The tool itself in the background (not a subshell), so that the signal reaches it.
  "$bin/train_resalign" "${train_args[@]}" --out "$dir" 2> "$dir.log" &
  local pid=$!
  if [ "$sig" != KILL ]; then
    # SIGINT/SIGTERM are handled once training has started (a background job
    # ignores SIGINT until then): count the delay from the first epoch.
    until grep -q "epoch 1/" "$dir.log" 2> /dev/null || ! kill -0 "$pid" 2> /dev/null; do sleep 0.05; done
  fi
  sleep "$delay"
  kill -s "$sig" "$pid" 2> /dev/null || true
  set +e
  wait "$pid"
  local rc=$?
  set -e
  echo "$delay $rc"
}

recovered=0
failures=0
total=0
check_trial() {  # check_trial NAME DIR DELAY RC EXPECTED_RC
  local name="$1" dir="$2" delay="$3" rc="$4" expect="$5" note=""
  total=$((total + 1))
  if [ "$rc" = 0 ]; then
    echo "FAIL $name: every attempt finished before its signal (last delay ${delay} s)"
    failures=$((failures + 1))
    return
  elif [ "$rc" != "$expect" ]; then
    echo "FAIL $name: exit $rc after the signal, expected $expect (see below)"
    tail -5 "$dir.log"
    failures=$((failures + 1))
    return
  elif [ "$expect" != 137 ] && [ -f "$dir/checkpoint.pt" ] && ! grep -q "checkpoint saved" "$dir.log"; then
    echo "FAIL $name: exit $rc but no 'checkpoint saved' in the log"
    failures=$((failures + 1))
    return
  fi
  if [ ! -f "$dir/checkpoint.pt" ]; then
    echo "FAIL $name: every attempt was stopped before the first checkpoint (last delay ${delay} s): nothing was resumed"
    failures=$((failures + 1))
    return
  fi
  train "$dir" --resume "$dir" 2>> "$dir.log"
  note="signal at ${delay} s, exit $rc, resumed at $(sed -n 's/.*resumed [^ ]* at \(epoch [0-9]*\(, step [0-9]*\)\?\).*/\1/p' "$dir.log" | tail -1)"
  if msg=$(same_run "$work/ref" "$dir" 2>&1); then
    recovered=$((recovered + 1))
    echo "ok   $name: $note; exported model and last weights equal the reference bit for bit"
  else
    failures=$((failures + 1))
    echo "FAIL $name: $note; $msg"
  fi
}

# A run that finished before its signal is not a trial: it is run again with
# the delay halved (the machine's speed varies), so every trial is a real kill.
# Nor is one stopped before its first checkpoint (a fresh start, not a resume):
# it is run again with the delay moved halfway to the reference's end.
signal_trial() {  # signal_trial NAME DIR SIGNAL EXPECTED_RC
  local name="$1" dir="$2" sig="$3" expect="$4" rc
  next_delay
  for attempt in 1 2 3 4; do
    rm -rf "$dir" "$dir.log"
    read -r delay rc < <(run_killed "$dir" "$sig" "$delay")
    if [ "$rc" = 0 ]; then
      delay=$(echo "scale=3; $delay / 2" | bc)
    elif [ ! -f "$dir/checkpoint.pt" ]; then
      echo "     $name: stopped at ${delay} s, before the first checkpoint; again later"
      delay=$(echo "scale=3; ($delay + $duration) / 2" | bc)
    else
      break
    fi
  done
  check_trial "$name" "$dir" "$delay" "$rc" "$expect"
}
for i in $(seq 1 "$trials"); do
  signal_trial "SIGKILL trial $i" "$work/kill$i" KILL 137
done
for sig in TERM INT; do
  signal_trial "SIG$sig" "$work/sig$sig" "$sig" $((128 + $(kill -l "$sig")))
done
echo "recovered $recovered of $total (SIGKILL trials: $trials, plus SIGTERM and SIGINT)"
[ "$failures" = 0 ]
