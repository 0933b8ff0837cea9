#!/usr/bin/env bash
# The GPU evidence in one command on the lent machine (docs/gpu.md), results flat in $OUT (or ./gpu_out):
#   bash benchmarks/gpu_suite.sh issue15                 # = sweep graph soak: ≤ 8 min on one H100, first compile included
#   bash benchmarks/gpu_suite.sh sweep graph soak profile mixed   # any subset, in this order
#   bash benchmarks/gpu_suite.sh train MINUTES           # both gaits side by side, MINUTES each
#   bash benchmarks/gpu_suite.sh --tiny issue15          # the same parts at tiny sizes on the CPU (a typo check)
# Every part logs into one file, $OUT/<tag>_suite.log (tag = <gpu name>_<UTC date>), and writes its data as
# <tag>_throughput.csv/.png (sweep: wheel models × worlds, bare-physics ceiling, humanoid, options), <tag>_soak.json,
# <tag>_step_profile.json; a failing or timed-out part does not stop the next one.
set -uo pipefail
tiny=0
if [ "${1:-}" = "--tiny" ]; then tiny=1; shift; fi
out="${OUT:-gpu_out}"; mkdir -p "$out"
day="$(date -u +%Y%m%d)"
if [ "$tiny" = 1 ]; then
  tag="cpu-tiny_$day"
  dev=(--device cpu)
else
  gpu="$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)"
  # the same slug as benchmarks.measure.default_tag: lower case, runs of other characters -> "-"
  tag="$(echo "$gpu" | tr 'A-Z' 'a-z' | sed -E 's/[^a-z0-9]+/-/g; s/^-+|-+$//g')_$day"
  dev=()
fi
log="$out/${tag}_suite.log"
stamp() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$log"; }
run() {  # run SECONDS CMD...: a hard cap per part, output appended to the log
  local cap="$1"; shift
  echo "+ $*" >> "$log"
  timeout "$cap" "$@" >> "$log" 2>&1
}
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo "no GPU (tiny run)"; } \
  | tee -a "$log"

# option sets measured at 4096 worlds, slices:9, after the sweep (each row compared with the default row)
variants=(
  "solver_iterations=5 ls_iterations=10"
  "solver_iterations=3 ls_iterations=5"
  "tolerance=1e-5"
  "nconmax=80 njmax=320"
  "num_mini_batches=2 disc_mini_batches=2"
  "fused_adam=true mixed_precision=true"
  "cone=elliptic"
  "warm_start=false"
)
if [ "$tiny" = 1 ]; then
  variants=("solver_iterations=5 ls_iterations=10" "num_mini_batches=2 disc_learning_epochs=1" "warm_start=false")
fi

[ $# -gt 0 ] || set -- issue15
parts=()
for part in "$@"; do
  if [ "$part" = issue15 ]; then parts+=(sweep graph soak); else parts+=("$part"); fi
done
i=0
while [ $i -lt ${#parts[@]} ]; do
  part="${parts[$i]}"; i=$((i + 1))
  stamp "start $part"
  case "$part" in
    sweep)
      if [ "$tiny" = 1 ]; then
        sizes=(--worlds 2 4 --figure-worlds 2 --wheel-models slices:1 sphere --other-worlds-wheel-models slices:1
               --env-steps 2 --warmup 1 --stats-steps 1 --train-iterations 1 --train-warmup 0 --num-steps-per-env 2)
      else
        # 4096 first (figure, cost ratio, options), then the best-rate count, then the small one; the
        # first configuration carries the ~3 min first compile
        sizes=(--worlds 4096 16384 1024 --figure-worlds 4096 --wheel-models slices:9 slices:1 slices:15
               --other-worlds-wheel-models slices:9 --env-steps 100 --warmup 10 --stats-steps 5
               --train-iterations 3 --train-warmup 1 --max-minutes 3.6 --variants-max-minutes 1.2)
      fi
      run 400 python3 -m benchmarks.throughput "${dev[@]}" "${sizes[@]}" --ceiling --variants "${variants[@]}" \
        --tag "$tag" --out-dir "$out"
      rc=$?
      # redraw figure and tables from whatever rows were written (also after a timeout)
      run 60 python3 -m benchmarks.throughput --from-csv "$out/${tag}_throughput.csv" --figure-worlds \
        "$([ "$tiny" = 1 ] && echo 2 || echo 4096)" ;;
    graph)
      run 120 python3 -m pytest -q -p no:cacheprovider tests/env/test_cuda_graph.py; rc=$? ;;
    soak)
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 5); else sizes=(--worlds 4096 --steps 20000 --max-minutes 0.8); fi
      run 120 python3 -m benchmarks.soak "${dev[@]}" "${sizes[@]}" --tag "$tag" --out-dir "$out"; rc=$? ;;
    profile)
      if [ "$tiny" = 1 ]; then sizes=(--worlds 2 --steps 2 --warmup 1); else sizes=(--worlds 4096 --steps 50 --warmup 10); fi
      run 240 python3 -m benchmarks.step_profile "${dev[@]}" "${sizes[@]}" --tag "$tag" --out-dir "$out"; rc=$? ;;
    mixed)
      run 240 python3 -m benchmarks.throughput "${dev[@]}" --worlds 4096 --wheel-models slices:9 --env-steps 20 \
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
ls -la "$out" | tee -a "$log"
