#!/usr/bin/env bash
# The GPU evidence in one command on the lent machine (docs/dev/gpu.md), results flat in $OUT (or ./gpu_out):
#   bash benchmarks/gpu_suite.sh issue28                 # = sweep28 stages soak28 big: issue 28's targets, ~10 min
#   bash benchmarks/gpu_suite.sh issue28b                # = sweep28b soak28 big stages: what issue28 did not reach, ~13 min
#                                                        #   (past one call: run it under gpu_detach.sh)
#   bash benchmarks/gpu_suite.sh issue15                 # = sweep graph soak: ~8 min on one H100, first compile included
#   bash benchmarks/gpu_suite.sh sweep graph soak profile mixed   # any subset, in this order
#   bash benchmarks/gpu_suite.sh skaters                 # the soak at 16384 worlds under each shipped policy, ~4 min
#   bash benchmarks/gpu_suite.sh skaters skaters_solimp  # and again with stiffer contacts (fewer rows), ~8 min
#   bash benchmarks/gpu_suite.sh skaters skaters_dt150   # and with 3 physics steps of 1/150 s per control step, ~8 min
#   bash benchmarks/gpu_suite.sh train150                # training env-steps/s at 16384 worlds, 200 vs 150 Hz physics, ~4 min
#   bash benchmarks/gpu_suite.sh train MINUTES           # both gaits side by side, MINUTES each
#   bash benchmarks/gpu_suite.sh --tiny issue15          # the same parts at tiny sizes on the CPU (a typo check)
#   bash benchmarks/gpu_suite.sh --pack-cache issue15    # also pack the Warp kernel cache into $OUT (free file slots)
# Every part logs into one file, $OUT/<tag>_suite.log (tag = <gpu name>_<UTC date>), and writes its data as
# <tag>_throughput.csv/.png (sweep: wheel models × worlds, bare-physics ceiling, humanoid, options; sweep28 and
# sweep28b: <tag>_issue28[b]_throughput.csv), <tag>_soak.json,
# <tag>_step_profile.json; a failing or timed-out part does not stop the next one. Each part has a hard time cap.
# Warp kernel cache: WARP_CACHE_PATH=.warp_cache; parts in .warp_cache_parts/ (an earlier --pack-cache, carried
# to the machine) are unpacked first, which saves most of the ~3 min first compile.
set -uo pipefail
tiny=0; pack_cache=0
while [ $# -gt 0 ]; do
  case "$1" in
    --tiny) tiny=1; shift ;;
    --pack-cache) pack_cache=1; shift ;;
    *) break ;;
  esac
done
out="${OUT:-gpu_out}"; mkdir -p "$out"
day="$(date -u +%Y%m%d)"
if [ "$tiny" = 1 ]; then
  tag="cpu-tiny_$day"
  dev=(--device cpu)
else
  gpu="$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)"
  # the same slug as benchmarks.common.default_tag: lower case, runs of other characters -> "-"
  tag="$(echo "$gpu" | tr 'A-Z' 'a-z' | sed -E 's/[^a-z0-9]+/-/g; s/^-+|-+$//g')_$day"
  dev=()
fi
export PYTHONUNBUFFERED=1
if [ "$tiny" = 0 ]; then  # the CPU keeps its usual (warm) cache
  mkdir -p .warp_cache
  export WARP_CACHE_PATH="$(cd .warp_cache && pwd)"
fi
cache_dir="${WARP_CACHE_PATH:-$HOME/.cache/warp}"
log="$out/${tag}_suite.log"
stamp() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$log"; }
run() {  # run SECONDS CMD...: a hard cap per part (×8 for --tiny: the CPU is slow), output appended to the log
  local cap="$1"; shift
  [ "$tiny" = 1 ] && cap=$((cap * 8))
  echo "+ $*" >> "$log"
  timeout "$cap" "$@" >> "$log" 2>&1
}
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo "no GPU (tiny run)"; } \
  | tee -a "$log"
if ls .warp_cache_parts/warp_cache.tgz.part* > /dev/null 2>&1; then
  run 60 python3 -m newton_skate.relay unpack-cache .warp_cache_parts "$cache_dir" || stamp "cache parts unusable"
fi
stamp "kernel cache $cache_dir: $(find "$cache_dir" -type f 2>/dev/null | wc -l) files"

# option sets measured at 4096 worlds, slices:9, right after its default row (each compared with it), most
# promising first: one change at a time. Simulator-only sets skip training (their effect is on the env step).
variants=(
  "solver_iterations=10 ls_iterations=20 train_iterations=0"
  "ground_contacts=wheels nconmax=144 njmax=766 train_iterations=0"
  "njmax=622 train_iterations=0"
  "num_mini_batches=2"
  "fused_adam=true"
  "num_learning_epochs=3"
  "solver_iterations=3 ls_iterations=5 train_iterations=0"
  "tolerance=1e-5 train_iterations=0"
)
# issue 28's variants at 16384 worlds, slices:9, each against the default row of the same run: the capacities
# before issue 28 (what the per-world contact bound costs), the dense constraint Jacobian (same equations; MuJoCo
# Warp picks sparse above 32 DoFs, ours has 37), 3 of 4 rows per contact (elliptic cone: the physics
# tests pass, their numbers move: benchmarks/README.md), fewer iteration caps, wheels-only ground contacts.
variants28=(
  "nconmax=144 njmax=766 train_iterations=0"
  "jacobian=dense train_iterations=0"
  "cone=elliptic train_iterations=0"
  "solver_iterations=3 ls_iterations=5 train_iterations=0"
  "ground_contacts=wheels train_iterations=0"
)
# the variants sweep28 did not reach on 2026-12-24 (its budget ran out after two: each 16384-world build is ~65 s);
# the full list in --tiny too, so that the CPU run checks these strings
variants28b=("${variants28[@]:2}")
if [ "$tiny" = 1 ]; then
  variants28=("nconmax=144 njmax=766 train_iterations=0" "cone=elliptic train_iterations=0")
  variants=("solver_iterations=10 ls_iterations=20 train_iterations=0" "ground_contacts=wheels train_iterations=0"
            "num_mini_batches=2 disc_updates=2 fused_adam=true")
fi

[ $# -gt 0 ] || set -- issue15
parts=()
for part in "$@"; do
  if [ "$part" = issue15 ]; then parts+=(sweep graph soak)
  elif [ "$part" = issue28 ]; then parts+=(sweep28 stages soak28 big)
  elif [ "$part" = issue28b ]; then parts+=(sweep28b soak28 big stages)  # stages again: its rolling rows were wrong
  else parts+=("$part"); fi
done
i=0
while [ $i -lt ${#parts[@]} ]; do
  part="${parts[$i]}"; i=$((i + 1))
  stamp "start $part"
  case "$part" in
    sweep)
      if [ "$tiny" = 1 ]; then
        sizes=(--worlds 2 4 --figure-worlds 4 --wheel-models slices:1 sphere --other-worlds-wheel-models slices:1
               --env-steps 2 --warmup 1 --stats-steps 1 --train-iterations 1 --train-warmup 0 --num-steps-per-env 2
               --variant-wheel-model slices:1)
      else
        # priority order (a cut budget drops the tail): 4096 slices:9 with its bare physics and the humanoid (it
        # carries the ~3 min first compile), the variants (1.0 min), 16384, 1024, then slices:1 / slices:15 at
        # 4096 (cost ratio); no new configuration after minute 5.1
        sizes=(--worlds 4096 16384 1024 --figure-worlds 4096 --wheel-models slices:9 slices:1 slices:15
               --other-worlds-wheel-models slices:9 --env-steps 100 --warmup 10 --stats-steps 5
               --train-iterations 3 --train-warmup 1 --max-minutes 5.1 --variants-max-minutes 1.0)
      fi
      run 365 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} "${sizes[@]}" --ceiling --variants "${variants[@]}" \
        --tag "$tag" --out-dir "$out"
      rc=$?
      # redraw figure and tables from whatever rows were written (also after a timeout)
      run 20 python3 -m benchmarks.throughput --from-csv "$out/${tag}_throughput.csv" --figure-worlds \
        "$([ "$tiny" = 1 ] && echo 4 || echo 4096)" ;;
    sweep28)
      # issue 28's targets in one sweep, priority order (a cut budget drops the tail): at 16384 worlds slices:9 env
      # + training + bare physics + humanoid (it carries the first compile), the variants (1.5 min), slices:1 and
      # slices:15 (cost ratio at the figure's world count), then slices:9 at 4096; no new configuration after 5.3 min
      if [ "$tiny" = 1 ]; then
        sizes=(--worlds 4 2 --figure-worlds 4 --wheel-models slices:9 slices:1 slices:15 --other-worlds-wheel-models
               slices:9 --env-steps 2 --warmup 1 --stats-steps 1 --train-iterations 1 --train-warmup 0
               --num-steps-per-env 2)
      else
        sizes=(--worlds 16384 4096 --figure-worlds 16384 --wheel-models slices:9 slices:1 slices:15
               --other-worlds-wheel-models slices:9 --env-steps 100 --warmup 10 --stats-steps 5
               --train-iterations 3 --train-warmup 1 --max-minutes 5.3 --variants-max-minutes 1.5)
      fi
      run 380 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} "${sizes[@]}" --ceiling --variants "${variants28[@]}" \
        --tag "${tag}_issue28" --out-dir "$out"
      rc=$?
      run 20 python3 -m benchmarks.throughput --from-csv "$out/${tag}_issue28_throughput.csv" --figure-worlds \
        "$([ "$tiny" = 1 ] && echo 4 || echo 16384)" ;;
    sweep28b)
      # the rest of sweep28, priority order (a cut budget drops the tail): at 16384 worlds slices:9 the env default
      # row (the variants' reference; no training, no ceiling: sweep28 has them), the remaining variants, then
      # slices:1 and slices:15 (cost ratio). ~70 s a configuration: no new one after 4.7 min, ~6 min in all
      if [ "$tiny" = 1 ]; then
        sizes=(--worlds 4 --figure-worlds 4 --wheel-models slices:9 slices:1 slices:15 --env-steps 2 --warmup 1
               --stats-steps 1 --train-iterations 0)
      else
        sizes=(--worlds 16384 --figure-worlds 16384 --wheel-models slices:9 slices:1 slices:15 --env-steps 100
               --warmup 10 --stats-steps 5 --train-iterations 0 --max-minutes 4.7 --variants-max-minutes 3.0)
      fi
      run 370 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} "${sizes[@]}" --variants "${variants28b[@]}" \
        --tag "${tag}_issue28b" --out-dir "$out"
      rc=$?
      run 20 python3 -m benchmarks.throughput --from-csv "$out/${tag}_issue28b_throughput.csv" --figure-worlds \
        "$([ "$tiny" = 1 ] && echo 4 || echo 16384)" ;;
    train150)
      # issue 28's training target at 150 Hz physics: slices:9 at 16384 worlds, today's env + training row, then the
      # same with 3 physics steps of 1/150 s per control step (1.23x env-side under the shipped policies, H100
      # 2026-12-25); ~65 s of build and ~1 min of timing each, ~4 min in all
      if [ "$tiny" = 1 ]; then
        sizes=(--worlds 4 --figure-worlds 4 --wheel-models slices:9 --env-steps 2 --warmup 1 --stats-steps 1
               --train-iterations 1 --train-warmup 0 --num-steps-per-env 2)
      else
        sizes=(--worlds 16384 --figure-worlds 16384 --wheel-models slices:9 --env-steps 100 --warmup 10
               --stats-steps 5 --train-iterations 3 --train-warmup 1 --variants-max-minutes 3.0)
      fi
      run 330 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} "${sizes[@]}" \
        --variants "physics_dt=0.006666666666666667 decimation=3" --tag "${tag}_train150" --out-dir "$out"; rc=$? ;;
    stages)
      # MuJoCo Warp's per-stage times on the GPU (CUDA events in a captured control step) with contacts / rows per
      # world, rolling and under random targets, defaults and the elliptic cone (fewer rows): where the solve goes
      if [ "$tiny" = 1 ]; then sizes=(--device cpu --worlds 2 --steps 2 --settle 1 --profile-steps 1)
      else sizes=(--device cuda:0 --worlds 4096 --steps 10 --settle 10 --profile-steps 5); fi
      run 150 python3 -m benchmarks.contact_rows "${sizes[@]}" --scenarios rolling random --sets defaults cone=elliptic \
        --tag "${tag}_issue28" --out-dir "$out"; rc=$? ;;
    soak28)
      # random actions with the training resets at 16384 worlds; peak contacts / rows beside the capacities
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 5); else sizes=(--worlds 16384 --steps 100000 --max-minutes 1.5 --sync-every 100); fi
      run 150 python3 -m benchmarks.soak ${dev[@]+"${dev[@]}"} "${sizes[@]}" --tag "${tag}_issue28" --out-dir "$out"; rc=$? ;;
    skaters|skaters_solimp|skaters_dt150)
      # what a relay chunk gets from a policy that skates (1.7x the rows of random actions on the CPU): the soak at
      # 16384 worlds with each shipped policy acting, its env-steps/s and rows per world beside soak28's;
      # skaters_solimp with stiffer contacts (solimp dmin / dmax 0.95 / 0.99: 1.05-1.07x on the H200, 2026-12-24);
      # skaters_dt150 with 3 physics steps of 1/150 s per 0.02 s control step instead of 4 of 1/200 s (the physics
      # tests pass with their numbers unchanged, CPU 2026-12-24), what a quarter fewer substeps buy
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 5); else sizes=(--worlds 16384 --steps 100000 --max-minutes 0.75 --sync-every 100); fi
      extra=(); suffix="$part"
      [ "$part" = skaters_solimp ] && extra=(--sim contact_solimp_dmin=0.95 contact_solimp_dmax=0.99)
      [ "$part" = skaters_dt150 ] && extra=(--sim physics_dt=0.006666666666666667 decimation=3)
      for gait in pump push; do
        run 150 python3 -m benchmarks.soak ${dev[@]+"${dev[@]}"} "${sizes[@]}" --gait "$gait" --checkpoint "policies/$gait" \
          ${extra[@]+"${extra[@]}"} --tag "${tag}_${gait}_${suffix}" --out-dir "$out"; rc=$?
      done ;;
    big)
      # 32768 worlds: runs, or its row records the out-of-memory error (status column) before the first step
      if [ "$tiny" = 1 ]; then sizes=(--worlds 8); else sizes=(--worlds 32768); fi
      run 150 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} "${sizes[@]}" --wheel-models slices:9 --env-steps 20 \
        --warmup 2 --stats-steps 2 --train-iterations 0 --tag "${tag}_big" --out-dir "$out"; rc=$? ;;
    graph)
      run 35 python3 -m pytest -q -p no:cacheprovider tests/env/test_cuda_graph.py; rc=$? ;;
    soak)
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 5); else sizes=(--worlds 4096 --steps 20000 --max-minutes 0.2 --sync-every 100); fi
      run 55 python3 -m benchmarks.soak ${dev[@]+"${dev[@]}"} "${sizes[@]}" --tag "$tag" --out-dir "$out"; rc=$? ;;
    profile)
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 2 --warmup 1); else sizes=(--worlds 4096 --steps 50 --warmup 10); fi
      run 240 python3 -m benchmarks.step_profile ${dev[@]+"${dev[@]}"} "${sizes[@]}" --tag "$tag" --out-dir "$out"; rc=$? ;;
    mixed)
      run 240 python3 -m benchmarks.throughput ${dev[@]+"${dev[@]}"} --worlds 4096 --wheel-models slices:9 --env-steps 20 \
        --warmup 5 --stats-steps 0 --train-iterations 3 --train-warmup 1 --mixed-precision --tag "${tag}_mixed" \
        --out-dir "$out"; rc=$? ;;
    train)
      minutes="${parts[$i]}"; i=$((i + 1))
      for gait in pump push; do
        timeout $(( ${minutes%.*} * 60 + 240 )) python3 train.py --gait "$gait" --run-name "gpu_$gait" \
          --log-root /tmp/runs --max-iterations 100000 --max-minutes "$minutes" --save-interval 25 \
          > "$out/train_$gait.log" 2>&1 &
      done
      wait
      rc=0
      for gait in pump push; do
        run_dir="/tmp/runs/$gait/gpu_$gait"  # deep folders do not come back: copy the results to the top
        cp "$(ls -v "$run_dir"/model_*.pt | tail -1)" "$out/${gait}_final.pt" || rc=1
        cp "$run_dir/exported/policy.onnx" "$out/${gait}_policy.onnx" || rc=1
        cp "$run_dir/exported/policy_contract.json" "$out/${gait}_policy_contract.json" || rc=1
        cp "$run_dir/config.json" "$out/${gait}_config.json" || rc=1
      done ;;
    *) echo "unknown part $part" | tee -a "$log" >&2; rc=2 ;;
  esac
  stamp "done $part (rc $rc)"
done
if [ "$pack_cache" = 1 ]; then
  stamp "pack kernel cache"
  run 60 python3 -m newton_skate.relay pack-cache "$cache_dir" "$out" --max-parts 3 || stamp "cache not packed"
fi
ls -la "$out" | tee -a "$log"
