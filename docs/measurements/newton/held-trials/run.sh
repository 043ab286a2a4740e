#!/bin/bash
# Newton on the small scenes of the README's Newton tables (2026-12-20, the pattern turn's
# held trials): `bash docs/measurements/newton/held-trials/run.sh OUT` from the repository
# root after `cargo build --release` (BIN=another binary); one line per scene (iterations, energy, Gauss–Newton
# steps, negative-mode steps, turns, the last turn's angle, factorizations, failed ones).
# The summaries kept here are such a run's: d33/d50/d100 = configs/dcone.toml at h = 0.03,
# 0.02, 0.01; a33/a50 = configs/dcone-default.toml at h = 0.03, 0.02; main = the main job.
set -euo pipefail
out=${1:?usage: run.sh OUT}; mkdir -p "$out"
run() { # name config [h]
  local n=$1 c=$2 h=${3:-} f=$out/$1.toml
  if [ -n "$h" ]; then sed "s/^thickness = .*/thickness = $h/" "$c" > "$f"; else cp "$c" "$f"; fi
  "${BIN:-target/release/thinsheet}" run "$f" --method newton --quiet --out "$out/$n" > /dev/null 2>&1 || true
  jq -r --arg n "$n" '"\($n) it \(.iterations) E \(.energy_total) gn \(.preconditioner.gauss_newton_steps) neg \(.preconditioner.negative_curvature_steps) turns \(.pattern_turns // [] | length) deg \(.pattern_turns // [] | map(.kept_degrees) | last) fact \(.preconditioner.factorizations) fail \(.preconditioner.failed_factorizations) \(.certificate.stability)"' "$out/$n/summary.json"
}
run d33 configs/dcone.toml 0.03
run d50 configs/dcone.toml 0.02
run d100 configs/dcone.toml 0.01
run a33 configs/dcone-default.toml 0.03
run a50 configs/dcone-default.toml 0.02
run main configs/dcone-default.toml
run thin configs/dcone-thin.toml
run force configs/dcone-force.toml
run ccone configs/ccone.toml
