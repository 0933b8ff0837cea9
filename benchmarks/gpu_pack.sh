#!/usr/bin/env bash
# Prepare .gpu/ for a GPU window (once per checkout): the GPU-side wheels (../shared/gpu/pack_wheels.sh), our CLIs'
# and the GPU tests' pure-Python wheels (.gpu/extra), and the wheel tar re-split into parts that fit one call's carry
# beside the tracked tree (64 MiB in all; the tree grows with policies/ and results, 43 MB on 2026-12-23).
#
#   bash benchmarks/gpu_pack.sh [--headroom MIB]   (headroom for .gpu/extra, install.sh and untracked files; 4)
# Prints the stash calls to make, one per part (docs/dev/gpu.md).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"; cd "$repo"
headroom=4
[ "${1:-}" = "--headroom" ] && headroom="$2"
tree_bytes=$(git ls-files -z | xargs -0 stat -c %s 2>/dev/null | awk '{s += $1} END {print s}')
part_mib=$(( (64 * 1048576 - tree_bytes) / 1048576 - headroom ))
[ "$part_mib" -ge 8 ] || { echo "gpu_pack.sh: the tracked tree ($((tree_bytes / 1048576)) MiB) leaves no room for wheel parts" >&2; exit 3; }
bash ../shared/gpu/pack_wheels.sh .gpu > /dev/null
python3 -m pip download -q --no-deps -d .gpu/extra tyro==1.0.17 docstring-parser typeguard pytest iniconfig pluggy packaging
tmp="$(mktemp -d)"
cat .gpu/part.* > "$tmp/wheels.tar" && rm .gpu/part.*
split -b "${part_mib}M" -d "$tmp/wheels.tar" .gpu/part.
rm -rf "$tmp"
echo "tracked tree $((tree_bytes / 1048576)) MiB: wheel parts of ${part_mib} MiB"
for part in .gpu/part.*; do
  echo "  bash .gpu/install.sh stash $part   (carry $part .gpu/install.sh .gpu/wheels.sha256)"
done
echo "then, with the last part or after it: bash .gpu/install.sh install (carry .gpu/extra too; docs/dev/gpu.md)"
