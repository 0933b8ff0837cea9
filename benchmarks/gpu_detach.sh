#!/usr/bin/env bash
# A GPU command that outlives its call: start it detached, then bring its results home with short polling calls.
# A machine taken back mid-call returns nothing of that call; a detached job loses only what the last poll had not
# yet brought home, and it is not bound by the 10-minute limit of one call. A detached process outlives its call on
# the lent machine (measured 2026-12-24), but the machine goes back after 30 s without a call: chain the polls.
#
#   bash benchmarks/gpu_detach.sh start NAME CMD...   # run CMD (one string or words) detached, OUT=/tmp/detached/NAME/out
#   bash benchmarks/gpu_detach.sh poll NAME [--wait S]
#     waits until the job ends or S seconds (default 45) have passed, then copies into $OUT:
#     - status_NAME.txt: running or its exit code, seconds since start, the last lines of its log;
#     - the files the job wrote to its OUT that no earlier poll brought home (its finished tars);
#     - snap_<run>.tar for each train.py run still going (under /tmp/ab_runs and /tmp/relay_runs) whose latest
#       checkpoint is newer than this job's start (runs of an earlier job are left alone): that checkpoint handed
#       over without evaluation (`relay handover --no-eval`) into a copy of the relay folder it continues
#       (state.pt, ONNX, progress row) with iterations.jsonl, as snapshots/<run>/...; the hand-overs of one poll
#       run side by side (each starts python, torch and Newton: ~45 s, one after another five took ~225 s).
#     8 files come back at most: the job's files first, then as many snapshots as fit (A/B runs, then relay runs,
#     each in name order).
#   Train with checkpoints to snapshot: gpu_ab.sh / gpu_relay.sh --save-interval 20.
# Here: tar -xf snap_<run>.tar (snapshots/<run>/ holds a relay folder: `--resume snapshots/<run>`, or
# `python -m newton_skate.relay evaluate snapshots/<run>`); the job's own files as its script says.
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"; cd "$repo"
root="${DETACH_ROOT:-/tmp/detached}"; out="${OUT:-gpu_out}"
ab_runs="${AB_RUNS:-/tmp/ab_runs}"; relay_runs="${RELAY_RUNS:-/tmp/relay_runs}"; ab_relays="${AB_RELAYS:-/tmp/ab_relays}"
usage() { echo "usage: gpu_detach.sh start NAME CMD... | poll NAME [--wait S]" >&2; exit 2; }
[ $# -ge 2 ] || usage
action="$1" name="$2"; shift 2
[[ "$name" =~ ^[A-Za-z0-9_.-]+$ ]] || { echo "gpu_detach.sh: NAME '$name' must be letters, digits, _ . -" >&2; exit 2; }
job="$root/$name"

case "$action" in
  start)
    [ $# -ge 1 ] || usage
    if [ -f "$job/pid" ] && kill -0 "$(cat "$job/pid")" 2> /dev/null; then
      echo "gpu_detach.sh: job '$name' is still running (pid $(cat "$job/pid"))" >&2; exit 2
    fi
    rm -rf "$job"; mkdir -p "$job/out"
    date +%s > "$job/started"
    # setsid: its own session, so the end of this call does not take it down; rc is written when it ends
    # GPU_DETACHED: the job's files come home over several polls, not bounded by one call's eight
    GPU_DETACHED=1 OUT="$job/out" setsid nohup bash -c 'bash -c "$1"; echo $? > "$2"' detached "$*" "$job/rc" \
      > "$job/log" 2>&1 < /dev/null &
    echo $! > "$job/pid"
    echo "[gpu_detach] started '$name' (pid $!): $*"
    ;;
  poll)
    wait_s=45
    while [ $# -gt 0 ]; do
      case "$1" in
        --wait) wait_s="$2"; shift 2 ;;
        *) echo "gpu_detach.sh: unknown option '$1'" >&2; exit 2 ;;
      esac
    done
    [ -d "$job" ] || { echo "gpu_detach.sh: no job '$name' under $root (start it first)" >&2; exit 2; }
    mkdir -p "$out"; touch "$job/fetched"
    t0=$(date +%s)
    while [ ! -f "$job/rc" ] && [ $(( $(date +%s) - t0 )) -lt "$wait_s" ]; do sleep 2; done
    state="running"; [ -f "$job/rc" ] && state="ended, rc $(cat "$job/rc")"
    slots=7  # one slot is the status file
    while IFS= read -r file; do  # the job's finished files not yet brought home, oldest first
      [ $slots -gt 0 ] || break
      base="$(basename "$file")"
      grep -qxF "$base $(stat -c %Y "$file")" "$job/fetched" && continue
      cp "$file" "$out/$base" && echo "$base $(stat -c %Y "$file")" >> "$job/fetched" && slots=$(( slots - 1 ))
    done < <(find "$job/out" -maxdepth 1 -type f ! -name '*.tmp' -printf '%T@ %p\n' | sort -n | cut -d' ' -f2-)
    snapshots=()
    if [ "$state" = running ]; then
      started="$(cat "$job/started")"
      arms=()
      for run in "$ab_runs"/*/* "$relay_runs"/*/*; do  # globs expand sorted: the same runs win the slots each poll
        [ -d "$run" ] && [ ${#arms[@]} -lt $slots ] || continue
        arm="$(basename "$run")"; gait="$(basename "$(dirname "$run")")"
        case "$run" in
          "$ab_runs"/*) final="ab_$arm.tar"; source="$ab_relays/$arm" ;;
          *) final="relay_$gait.tar"; source="policies/$gait" ;;
        esac
        [ -f "$job/out/$final" ] && continue  # that run has ended: its own tar comes home instead
        # the newest checkpoint at least 10 s old (a younger one may still be being written)
        ckpt="$(find "$run" -maxdepth 1 -name 'model_*.pt' ! -newermt "10 seconds ago" -printf '%T@ %p\n' \
                | sort -n | tail -n 1 | cut -d' ' -f2-)"
        [ -n "$ckpt" ] || continue
        # older than this job: a run an earlier job left behind (/tmp outlives jobs), not worth a hand-over
        [ -n "$(find "$ckpt" -newermt "@$started")" ] || continue
        snap="$job/snapshots/$arm"; rm -rf "$snap"; mkdir -p "$snap"
        [ -f "$source/progress.csv" ] && cp -r "$source/." "$snap/"
        rm -f "$job/snap_$arm.result"
        (  # in the background: the tar only after its hand-over succeeded; the result line for the status file
          if python3 -m newton_skate.relay handover --run "$run" --out "$snap" --checkpoint "$ckpt" --no-eval \
               > "$job/snap_$arm.log" 2>&1; then
            for f in iterations.jsonl config.json relay_chunk.json; do [ -f "$run/$f" ] && cp "$run/$f" "$snap/"; done
            rm -f "$snap/optimizer.pt"
            if tar -cf "$out/snap_$arm.tar" -C "$job" "snapshots/$arm"; then
              echo "$arm@$(basename "$ckpt" .pt)"
            else
              rm -f "$out/snap_$arm.tar"; echo "$arm: tar failed"
            fi
          else
            echo "$arm: hand-over failed: $(tail -n 1 "$job/snap_$arm.log")"
          fi > "$job/snap_$arm.result"
        ) &
        arms+=("$arm")
      done
      wait
      for arm in "${arms[@]}"; do snapshots+=("$(cat "$job/snap_$arm.result")"); done
    fi
    {
      echo "job $name: $state, $(( $(date +%s) - $(cat "$job/started") )) s since start"
      echo "snapshots: ${snapshots[*]:-none}"
      echo "--- log tail"; tail -n 40 "$job/log"
    } > "$out/status_$name.txt"
    cat "$out/status_$name.txt"; ls -la "$out"
    ;;
  *) usage ;;
esac
