#!/usr/bin/env bash
# A relay chunk and the A/B's other arms in one command on one GPU: the relay trains today's defaults for both gaits
# (gpu_relay.sh, with hand-over), and beside it gpu_ab.sh trains the arms given here, so the A/B's "new" arms are the
# relay's own chunk and no GPU minute is spent twice. The kernel cache is packed into the file slots left at the end.
#
#   bash benchmarks/gpu_ab_relay.sh [--minutes M] [--envs N] [--fresh] [--trials N] [--relay "pump push"] \
#        [--save-interval K] ARM_SPEC ...   (--save-interval: passed to both scripts, for gpu_detach.sh's snapshots)
#   ARM_SPEC as in gpu_ab.sh (name:gait[:KEY=VALUE;...]); --relay: the gaits whose relay chunk runs (2 files each
#   come back), so at most 8 - 2 x (relay gaits) arms: 6 beside the Pump relay alone, 4 beside both (an arm that
#   hands over needs no cache slot).
# Here: tar -xf each returned tar; the relay's iterations.jsonl is under logs/relay/<run>/, the arms' under
# benchmarks/results/<stamp>_ab/<arm>/ (copy the relay's in as <gait>_new/ before python -m benchmarks.ab_report).
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"; cd "$repo"
minutes=4; envs=4096; fresh=(); trials=16; out="${OUT:-gpu_out}"; arms=(); relay_gaits="pump push"; save=()
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --envs) envs="$2"; shift 2 ;;
    --fresh) fresh=(--fresh); shift ;;
    --trials) trials="$2"; shift 2 ;;
    --relay) relay_gaits="$2"; shift 2 ;;
    --save-interval) save=(--save-interval "$2"); shift 2 ;;
    -*) echo "gpu_ab_relay.sh: unknown option '$1'" >&2; exit 2 ;;
    *) arms+=("$1"); shift ;;
  esac
done
read -ra gaits <<< "$relay_gaits"
[ ${#gaits[@]} -ge 1 ] || { echo "gpu_ab_relay.sh: --relay needs at least one gait" >&2; exit 2; }
max_arms=$(( 8 - 2 * ${#gaits[@]} ))
[ ${#arms[@]} -le $max_arms ] || {
  echo "gpu_ab_relay.sh: at most $max_arms arms beside the relay of ${#gaits[@]} gait(s) (8 files come back)" >&2; exit 2; }
mkdir -p "$out"; export OUT="$out"
bash benchmarks/gpu_relay.sh "${fresh[@]}" "${save[@]}" --minutes "$minutes" --envs "$envs" --trials "$trials" \
  "${gaits[@]}" & relay=$!
if [ ${#arms[@]} -gt 0 ]; then
  sleep 5  # the relay first: its unpacked kernel cache (if carried) then serves the arms too
  bash benchmarks/gpu_ab.sh "${save[@]}" --minutes "$minutes" --envs "$envs" --trials "$trials" "${arms[@]}" \
    > /tmp/gpu_ab_stdout.log 2>&1
fi
wait $relay
[ -f /tmp/gpu_ab_stdout.log ] && tail -n 20 /tmp/gpu_ab_stdout.log
used=$(find "$out" -type f | wc -l)
[ $(( 8 - used )) -gt 0 ] && { python3 -m newton_skate.relay pack-cache .warp_cache "$out" --max-parts $(( 8 - used )) || true; }
ls -la "$out"
