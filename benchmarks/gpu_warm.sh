#!/usr/bin/env bash
# Compile every kernel a relay chunk or an A/B arm uses (both gaits: training, the hand-over's evaluation from rest,
# the ONNX export) at a small size, and pack the Warp kernel cache into $OUT. A window taken back mid-command returns
# nothing, and a cold start-up costs ~117 s per process: run this first, as its own short command (~2.5 min cold), so
# the cache comes home even if the training command after it is lost. The cache stays on the machine for the later
# calls (the training scripts read .warp_cache by default).
#
#   bash benchmarks/gpu_warm.sh [--envs N] [--cache DIR] [--max-parts K] [pump] [push]
#   --envs N       worlds per gait while compiling (the kernels do not depend on it), 256
#   --cache DIR    the Warp kernel cache, .warp_cache
#   --max-parts K  cache parts packed into $OUT (<= 16 MiB each; 8 files come back at most), 8
# The copies of the relays it hands over to go to $WARM_RELAYS (default /tmp/warm_relays); policies/ stays as it is.
# Here: copy the returned warp_cache.tgz.partNN into .warp_cache_parts/ (gpu_relay.sh and gpu_ab.sh unpack it).
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"; cd "$repo"
envs=256; cache=.warp_cache; max_parts=8; out="${OUT:-gpu_out}"; gaits=(); relays_root="${WARM_RELAYS:-/tmp/warm_relays}"
while [ $# -gt 0 ]; do
  case "$1" in
    --envs) envs="$2"; shift 2 ;;
    --cache) cache="$2"; shift 2 ;;
    --max-parts) max_parts="$2"; shift 2 ;;
    pump|push) gaits+=("$1"); shift ;;
    *) echo "gpu_warm.sh: unknown argument '$1' (gaits: pump push; options: see the header)" >&2; exit 2 ;;
  esac
done
[ ${#gaits[@]} -gt 0 ] || gaits=(pump push)
mkdir -p "$out" "$cache"
cache="$(cd "$cache" && pwd)"  # absolute: Warp resolves WARP_CACHE_PATH from its own working directory
export WARP_CACHE_PATH="$cache" PYTHONUNBUFFERED=1
t_start=$(date +%s)
stamp() { echo "[gpu_warm $(date -u +%H:%M:%S) +$(( $(date +%s) - t_start ))s] $*"; }

warm_gait() {  # one iteration and a tiny hand-over on a copy of the relay
  local gait="$1" relay="$relays_root/$1" resume=()
  rm -rf "$relay"; mkdir -p "$relay"
  if [ -f "policies/$gait/state.pt" ]; then cp -r "policies/$gait/." "$relay/"; resume=(--resume "$relay"); fi
  python3 train.py --gait "$gait" --num-envs "$envs" --max-iterations 1 --run-name "warm_$gait" \
    --log-root /tmp/warm_runs --overwrite "${resume[@]}" --handover "$relay" --handover-trials 1 \
    --handover-time-scale 0.1 > "/tmp/warm_$gait.log" 2>&1
}
stamp "compiling for ${gaits[*]} ($envs worlds each) into $cache"
pids=()
for gait in "${gaits[@]}"; do warm_gait "$gait" & pids+=($!); done
rc=0
for i in "${!pids[@]}"; do
  wait "${pids[$i]}" || { rc=1; stamp "${gaits[$i]}: train.py failed"; }
  tail -n 15 "/tmp/warm_${gaits[$i]}.log"
done
stamp "kernel cache: $(find "$cache" -type f | wc -l) files, $(du -sh "$cache" | cut -f1)"
used=$(find "$out" -type f | wc -l); free=$(( max_parts < 8 - used ? max_parts : 8 - used ))
if [ $free -gt 0 ]; then
  python3 -m newton_skate.relay pack-cache "$cache" "$out" --max-parts "$free" || { stamp "cache not packed"; rc=1; }
else
  stamp "no file slot left for the kernel cache"
fi
ls -la "$out"
stamp "done (rc $rc)"
exit $rc
