#!/usr/bin/env bash
# Side-by-side A/B of training settings on one GPU: one train.py process per arm, all at once, each with a wall-clock
# budget; each arm's iterations.jsonl, config.json and log tail come back in $OUT/ab_<arm>.tar as soon as it ends.
#
#   bash benchmarks/gpu_ab.sh [--minutes M] [--envs N] [--seed S] [--out DIR] [--cache DIR] [--pack-cache] \
#        [--results DIR] [--save-interval K] [--trials N] ARM_SPEC [ARM_SPEC ...]
#   --save-interval K: a checkpoint every K iterations (default: only the last; gpu_detach.sh snapshots them)
#   --pack-cache: the Warp kernel cache into the $OUT slots the tars leave (8 files come back), or up to 4 parts
#              under gpu_detach.sh (GPU_DETACHED=1), whose polls bring them home one call after another
#   --trials N: hand-over evaluation trials per command of the arms that hand over (16; 1 for a CPU dry run, where 16
#              do not finish inside an arm's time cap)
#   --results DIR: where the arms' logs are kept and tarred from (default benchmarks/results/<UTC stamp>_ab)
#   ARM_SPEC = name:gait[:KEY=VALUE[;KEY=VALUE...]]   (train.py --set overrides, ";"-separated; none = the defaults;
#              the key num_envs=N sets that arm's worlds instead of --envs; resume=DIR branches the arm off a relay
#              folder, e.g. resume=policies/push: its networks, normalisers, counters and stored --set list, no hand-over;
#              handover=1 with resume=DIR: the arm trains a copy of DIR ($AB_RELAYS/<arm>, default /tmp/ab_relays)
#              and hands over to it (the relay's evaluation from rest, progress row, state, ONNX), which comes back
#              in the arm's tar as <arm>/relay/: a branch the relay can continue from if it wins);
#              handover=new, without resume=: a fresh arm that hands over to a new, empty $AB_RELAYS/<arm> (a new
#              relay that comes back the same way, so a fresh arm that wins can be continued);
#              fresh_d=1 with resume=: train.py --fresh-discriminator (the resumed policy meets an untrained D)
#   e.g.  push_sigma1:push:'resume=policies/push;handover=1;env.reward_params.sigma_lin_vel=1.0'
#         pump_new:pump  'pump_old:pump:env.reset.speed_tolerance=0.05;ppo.learning_rate=1e-3'  pump_16k:pump:num_envs=16384
#
# Unpack here with: tar -xf <files_at>/ab_<arm>.tar  (writes benchmarks/results/<stamp>_ab/<arm>/...), then
# python -m benchmarks.branch_points keep benchmarks/results/<stamp>_ab/*/relay (the ignored state and ONNX outlive
# the checkout only in git history) and python -m benchmarks.ab_report benchmarks/results/<stamp>_ab.
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"; cd "$repo"
minutes=5; envs=4096; seed=42; out="${OUT:-gpu_out}"; cache=.warp_cache; parts=.warp_cache_parts; pack_cache=0
save_interval=1000000; trials=16; arms=(); stamp_dir="benchmarks/results/$(date -u +%Y%m%d_%H%M)_ab"
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --envs) envs="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --cache) cache="$2"; shift 2 ;;
    --results) stamp_dir="$2"; shift 2 ;;
    --pack-cache) pack_cache=1; shift ;;
    --save-interval) save_interval="$2"; shift 2 ;;
    --trials) trials="$2"; shift 2 ;;
    -*) echo "gpu_ab.sh: unknown option '$1'" >&2; exit 2 ;;
    *) arms+=("$1"); shift ;;
  esac
done
[[ $trials =~ ^[1-9][0-9]*$ ]] || { echo "gpu_ab.sh: --trials needs a positive whole number, got '$trials'" >&2; exit 2; }
[ ${#arms[@]} -gt 0 ] || { echo "gpu_ab.sh: give at least one arm name:gait[:KEY=VALUE,...]" >&2; exit 2; }
[ ${#arms[@]} -le 7 ] || { echo "gpu_ab.sh: at most 7 arms (8 files come back, one per arm)" >&2; exit 2; }
for spec in "${arms[@]}"; do
  keys=";${spec#*:*:};"
  if [[ $keys == *";handover=new;"* && $keys == *";resume="* ]]; then
    echo "gpu_ab.sh: arm '${spec%%:*}': handover=new starts a new relay; with resume=DIR use handover=1" >&2; exit 2
  fi
  if [[ $keys == *";fresh_d=1;"* && $keys != *";resume="* ]]; then
    echo "gpu_ab.sh: arm '${spec%%:*}': fresh_d=1 needs resume=DIR (a fresh arm's D is untrained anyway)" >&2; exit 2
  fi
  if [[ $keys == *";handover=1;"* && $keys != *";resume="* ]]; then
    echo "gpu_ab.sh: arm '${spec%%:*}': handover=1 needs resume=DIR (a relay folder to branch off)" >&2; exit 2
  fi
done
relays_root="${AB_RELAYS:-/tmp/ab_relays}"
mkdir -p "$out" "$cache"
cache="$(cd "$cache" && pwd)"
export WARP_CACHE_PATH="$cache" PYTHONUNBUFFERED=1
t_start=$(date +%s)
stamp() { echo "[gpu_ab $(date -u +%H:%M:%S) +$(( $(date +%s) - t_start ))s] $*"; }
if [ -d "$parts" ] && ls "$parts"/warp_cache.tgz.part* > /dev/null 2>&1; then
  python3 -m newton_skate.relay unpack-cache "$parts" "$cache" || stamp "cache parts unusable, compiling afresh"
fi
python3 -c "import torch, warp, newton, rsl_rl; print('[gpu_ab] torch', torch.__version__, 'warp', warp.__version__, \
torch.cuda.get_device_name(0) if torch.cuda.is_available() else 'cpu')" || { stamp "install check failed"; exit 3; }

run_arm() {
  local spec="$1" name gait sets=() flags=() resume=() handover=() resume_dir="" branch=0 rundir arm_envs="$envs"
  name="${spec%%:*}"; local rest="${spec#*:}"; gait="${rest%%:*}"
  if [ "$rest" != "$gait" ]; then
    IFS=';' read -ra kvs <<< "${rest#*:}"
    for kv in "${kvs[@]}"; do
      case "$kv" in
        num_envs=*) arm_envs="${kv#num_envs=}" ;;
        resume=*) resume_dir="${kv#resume=}"; resume=(--resume "$resume_dir") ;;
        handover=1) branch=1 ;;
        handover=new) branch=2 ;;
        fresh_d=1) flags+=(--fresh-discriminator) ;;
        *) sets+=(--set "$kv") ;;
      esac
    done
  fi
  rundir="/tmp/ab_runs/$gait/$name"
  local relay_dir="$relays_root/$name"
  if [ "$branch" = 1 ]; then  # a copy of the relay folder: the branch hands over to it, the relay stays as it is
    rm -rf "$relay_dir"; mkdir -p "$relays_root"; cp -r "$resume_dir" "$relay_dir"
    resume=(--resume "$relay_dir"); handover=(--handover "$relay_dir" --handover-trials "$trials")
  elif [ "$branch" = 2 ]; then  # a fresh arm starts a new relay in an empty folder
    rm -rf "$relay_dir"; mkdir -p "$relay_dir"; handover=(--handover "$relay_dir" --handover-trials "$trials")
  fi
  # --verbose: train.py's quiet output sets Warp's log level above INFO, which drops the module lines kept below
  timeout $(( ${minutes%.*} * 60 + 300 )) python3 train.py --verbose --gait "$gait" --num-envs "$arm_envs" --seed "$seed" \
    --max-iterations 1000000 --max-minutes "$minutes" --save-interval "$save_interval" --run-name "$name" \
    --log-root /tmp/ab_runs --overwrite "${resume[@]}" "${handover[@]}" "${flags[@]}" "${sets[@]}" > "/tmp/ab_$name.log" 2>&1
  local rc=$?
  local keep="$stamp_dir/$name"; mkdir -p "$keep"
  tail -n 80 "/tmp/ab_$name.log" > "$keep/train_tail.log"
  # Warp's module lines (the log's head, which the tail drops): what the kernel cache saved, module by module
  grep "load on device" "/tmp/ab_$name.log" > "$keep/module_loads.log"
  echo "$spec rc=$rc" > "$keep/arm.txt"
  for f in config.json iterations.jsonl relay_chunk.json; do [ -f "$rundir/$f" ] && cp "$rundir/$f" "$keep/"; done
  [ "$branch" != 0 ] && { rm -rf "$keep/relay"; cp -r "$relay_dir" "$keep/relay"; }
  tar -cf "$out/ab_$name.tar.tmp" "$keep" && mv "$out/ab_$name.tar.tmp" "$out/ab_$name.tar"
  stamp "$name ($gait): rc $rc, $(wc -l < "$rundir/iterations.jsonl" 2>/dev/null || echo 0) iterations;" \
    "Warp modules $(grep -c "(cached)" "$keep/module_loads.log") cached, $(grep -c "(compiled)" "$keep/module_loads.log") compiled"
}
stamp "arms: ${arms[*]} ($envs envs each, --max-minutes $minutes)"
pids=()
for spec in "${arms[@]}"; do run_arm "$spec" & pids+=($!); sleep 2; done
for pid in "${pids[@]}"; do wait "$pid"; done
if [ "$pack_cache" = 1 ]; then
  used=$(find "$out" -type f | wc -l); free=$(( 8 - used ))
  # under gpu_detach.sh the polls bring the job's files home over several calls: the cache may take 4 parts
  [ "${GPU_DETACHED:-0}" = 1 ] && free=4
  [ $free -gt 0 ] && { python3 -m newton_skate.relay pack-cache "$cache" "$out" --max-parts "$free" || stamp "cache not packed"; }
fi
python3 -m benchmarks.ab_report "$stamp_dir" || true
stamp "done"
