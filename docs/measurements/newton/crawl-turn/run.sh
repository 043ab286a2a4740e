#!/bin/bash
# Newton on the paper lattice by continuation in thickness: each R/h started from the
# relaxed state of the one before (`run --start`), R/h = 433 from the one-fold cone; then
# the paper sheet and R/h = 1732 from the cone for the comparison. From the repository root
# after `cargo build --release`: `bash docs/measurements/newton/crawl-turn/run.sh OUT`
# (BIN=another binary). Each run's summary, convergence and rim.json are copied next to
# this script; OUT keeps the states.
set -uo pipefail
out=${1:?usage: run.sh OUT}; mkdir -p "$out"
bin=${BIN:-target/release/thinsheet}
here=docs/measurements/newton/crawl-turn
scene() { case $1 in 866) echo configs/dcone-paper.toml;; *) echo docs/measurements/newton/paper-$1/scene.toml;; esac; }
run() { # name R/h [start-name] [max-iters]
  local n=$1 rh=$2 start=${3:-} max=${4:-400} args=()
  [ -n "$start" ] && args=(--start "$out/$start/state.vtu")
  /usr/bin/time -f "%e s wall, %M kB peak" "$bin" run "$(scene "$rh")" --method newton --quiet --out "$out/$n" \
    --max-iters "$max" "${args[@]}" > "$out/$n.log" 2>&1
  mkdir -p "$here/$n"; cp "$out/$n"/{summary.json,convergence.csv,rim.json} "$out/$n.log" "$here/$n/" 2>/dev/null
  jq -r --arg n "$n" '"\($n) it \(.iterations) s \(.wall_seconds|floor) E \(.energy_total) gn \(.preconditioner.gauss_newton_steps) turns \(.pattern_turns // [] | map(.kept_degrees)) \(.certificate.stability // "-") \(.status)"' "$out/$n/summary.json"
}
run c433 433
run s866 866 c433
run s1732 1732 s866
run s3464 3464 s1732 300
run c866 866
run c1732 1732
