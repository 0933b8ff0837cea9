#!/usr/bin/env bash
# The GPU evidence in one command on the lent machine (docs/gpu.md), results under $OUT (or ./gpu_out):
#   bash benchmarks/gpu_suite.sh graph profile sweep mixed     # any subset, in this order
#   bash benchmarks/gpu_suite.sh train MINUTES                 # both gaits side by side, MINUTES each
# Each part logs to $OUT/<part>.log and a failing part does not stop the next one.
set -uo pipefail
out="${OUT:-gpu_out}"; mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$out/gpu.txt"
stamp() { echo "[$(date +%H:%M:%S)] $*"; }
while [ $# -gt 0 ]; do
  part="$1"; shift
  stamp "start $part"
  case "$part" in
    graph)   python3 -m pytest -q -p no:cacheprovider tests/env/test_cuda_graph.py > "$out/graph.log" 2>&1 ;;
    profile) python3 -m benchmarks.step_profile --worlds 4096 --steps 50 --warmup 10 --out-dir "$out" > "$out/profile.log" 2>&1 ;;
    sweep)   python3 -m benchmarks.throughput --worlds 4096 16384 --wheel-models slices:9 slices:1 slices:15 \
               --env-steps 100 --warmup 10 --stats-steps 5 --train-iterations 3 --train-warmup 1 --max-minutes 2.2 \
               --out-dir "$out" > "$out/sweep.log" 2>&1 ;;
    mixed)   python3 -m benchmarks.throughput --worlds 4096 --wheel-models slices:9 --env-steps 20 --warmup 5 \
               --stats-steps 0 --train-iterations 3 --train-warmup 1 --mixed-precision --tag mixed_precision \
               --out-dir "$out" > "$out/mixed.log" 2>&1 ;;
    train)   minutes="$1"; shift
             for gait in pump push; do
               timeout $(( ${minutes%.*} * 60 + 240 )) python3 train.py --gait "$gait" --run-name "gpu_$gait" \
                 --log-root /tmp/runs --max-iterations 100000 --max-minutes "$minutes" --save-interval 25 \
                 > "$out/train_$gait.log" 2>&1 &
             done
             wait
             for gait in pump push; do
               run="/tmp/runs/$gait/gpu_$gait"  # deep folders do not come back: copy the results to the top
               cp "$(ls -v "$run"/model_*.pt | tail -1)" "$out/${gait}_final.pt"
               cp "$run/exported/policy.onnx" "$out/${gait}_policy.onnx"
               cp "$run/exported/policy_contract.json" "$out/${gait}_policy_contract.json"
               cp "$run/config.json" "$out/${gait}_config.json"
             done ;;
    *) echo "unknown part $part" >&2 ;;
  esac
  stamp "done $part (rc $?)"; tail -n 14 "$out/$part.log" 2>/dev/null
done
