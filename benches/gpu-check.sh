#!/usr/bin/env bash
# GPU check for a machine with a real GPU (about 5 minutes on an H100, most of it the build):
#   1. build the GPU tests and the GPU benchmark (release);
#   2. run tests/gpu_consistency.rs (GPU vs CPU, every shader variant, built-ins, limits);
#   3. run benches/gpu.rs: evaluations/s and FIRE iterations/s for d-cones of ~10k, 68k,
#      270k and 1M points in f32 and f64, beside the memory floor (bytes one evaluation must
#      move ÷ memory bandwidth), written to one table file;
#   4. the speed/accuracy frontier of the thick d-cone with every configuration, the GPU
#      ones included (thinsheet frontier --gpu; charts and runs.csv in target/gpu-frontier).
#
# Usage: benches/gpu-check.sh [BANDWIDTH_GBS] [OUT_FILE]
#   BANDWIDTH_GBS  device memory bandwidth for the floor (default $THINSHEET_BANDWIDTH_GBS,
#                  else 3350 = H100 SXM; H100 PCIe ≈ 2000, H200 ≈ 4800, A100 80GB ≈ 2039)
#   OUT_FILE       table file (default target/gpu-check.md)
# Environment: WGPU_BACKEND (default vulkan), WGPU_ADAPTER_NAME, GPU_CHECK_POINTS
#   (default 10k,68k,270k,1M), GPU_CHECK_BUDGET (seconds per measurement, default 1),
#   THINSHEET_PREBUILT=DIR to use prebuilt test/bench executables from DIR instead of
#   building (gpu_consistency, gpu_bench; for machines without the crates registry).
set -euo pipefail
cd "$(dirname "$0")/.."

BW="${1:-${THINSHEET_BANDWIDTH_GBS:-3350}}"
OUT="${2:-target/gpu-check.md}"
POINTS="${GPU_CHECK_POINTS:-10k,68k,270k,1M}"
BUDGET="${GPU_CHECK_BUDGET:-1}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
mkdir -p "$(dirname "$OUT")"

t0=$(date +%s)
echo "== device"
(command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader) || true

if [ -n "${THINSHEET_PREBUILT:-}" ]; then
  CONSISTENCY="$THINSHEET_PREBUILT/gpu_consistency"
  BENCH="$THINSHEET_PREBUILT/gpu_bench"
else
  echo "== build (release)"
  cargo build --release --test gpu_consistency --bench gpu --bin thinsheet 2>&1 | tail -n 3
  pick() { ls -t target/release/deps/"$1"-* | grep -v '\.d$' | head -n 1; }
  CONSISTENCY="$(pick gpu_consistency)"
  BENCH="$(pick gpu)"
fi
THINSHEET="${THINSHEET_PREBUILT:+$THINSHEET_PREBUILT/thinsheet}"
THINSHEET="${THINSHEET:-target/release/thinsheet}"
echo "build done after $(( $(date +%s) - t0 )) s"

echo "== tests/gpu_consistency.rs"
status=0
"$CONSISTENCY" --test-threads=1 --nocapture > target/gpu-check-tests.log 2>&1 || status=$?
grep -v "compiled " target/gpu-check-tests.log | grep -v "^adapter: " | tail -n 80
grep -m1 "^adapter: " target/gpu-check-tests.log || true
echo "consistency tests: exit status $status, done after $(( $(date +%s) - t0 )) s (full log target/gpu-check-tests.log)"

echo "== benchmark ($POINTS, f32 and f64, floor at $BW GB/s)"
"$BENCH" --bench --points "$POINTS" --precision f32,f64 --bandwidth "$BW" --budget "$BUDGET" --out "$OUT"
echo "== frontier of the thick d-cone (every configuration, GPU ones included)"
"$THINSHEET" frontier configs/dcone.toml --gpu --no-map --no-lattices --max-seconds 30 \
  --out target/gpu-frontier --quiet || status=$?
cat target/gpu-frontier/dcone/runs.csv || true
echo "== done after $(( $(date +%s) - t0 )) s; table in $OUT"
exit "$status"
