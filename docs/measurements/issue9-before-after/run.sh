#!/usr/bin/env bash
# Issue 9's "benchmarks show no slowdown": the evaluation benchmark (CPU and lavapipe) and
# the default d-cone's convergence table, before the architecture work (b178c72, the parent
# of the Solver-interface commit 16a8762) and after it, alternated in one session so that
# the machine's load hits both alike. Usage: run.sh OLD_BINARY NEW_BINARY
set -euo pipefail
old=$1 new=$2
here="$(cd "$(dirname "$0")" && pwd)"
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan} XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
for round in 1 2 3; do
  for which in old new; do
    bin=${!which}
    "$bin" bench --gpu --rings 58,150 --seconds 2 > "$here/eval-$which-$round.txt" 2>&1
  done
done
for which in old new; do
  bin=${!which}
  "$bin" bench --converge 0.03 > "$here/converge-$which.txt" 2>&1
done
