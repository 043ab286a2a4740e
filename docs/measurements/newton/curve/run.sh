#!/bin/bash
# Newton's curved step on symmetric reductions (README, "Newton's method", the symmetric
# crawl): every Newton run on a reduction that the README quotes, with this build and with
# BEFORE (a build of the code before the curve), one after the other. From the repository
# root after `cargo build --release`:
#   BEFORE=path/to/old/thinsheet bash docs/measurements/newton/curve/run.sh OUT START1732
# START1732: the whole sheet's R/h = 1732 minimum (the state of
# `docs/measurements/newton/crawl-turn/run.sh`'s s1732). Summaries, rim values, convergence
# tables and logs are copied next to this script (after/NAME, before/NAME); OUT keeps the
# states. Prints one line per run; results.txt collects them.
set -uo pipefail
out=${1:?usage: run.sh OUT START1732}; start1732=${2:?usage: run.sh OUT START1732}
after=${BIN:-target/release/thinsheet}; before=${BEFORE:?BEFORE=the build without the curve}
here=docs/measurements/newton/curve
sym=docs/measurements/symmetry
one() { # which bin name scene [run args…]
  local which=$1 bin=$2 n=$3 scene=$4; shift 4
  local o="$out/$which/$n"
  mkdir -p "$out/$which" "$here/$which/$n"
  /usr/bin/time -f "%e s wall, %M kB peak" "$bin" run "$scene" --method newton --quiet --out "$o" \
    --max-iters 400 "$@" > "$o.log" 2>&1
  cp "$o"/{summary.json,convergence.csv,rim.json} "$o.log" "$here/$which/$n/" 2>/dev/null
  jq -r --arg w "$which" --arg n "$n" '"\($w) \($n) it \(.iterations) ev \(.evaluations) curve \(.preconditioner.curve_steps // 0) s \(.wall_seconds|floor) E \(.energy_total) \(.certificate.stability // "-") λ_min \(.certificate.lowest_eigenvalues[0] // "-") \(.status)"' \
    "$o/summary.json" | tee -a "$here/results.txt"
}
both() { # name scene [args…]; a chain's --start names the same build's state via @
  local n=$1 scene=$2; shift 2
  for which in before after; do
    local bin=$before; [ $which = after ] && bin=$after
    one $which "$bin" "$n" "$scene" "${@//@/$out/$which}"
  done
}
both ccone-wedge $sym/ccone-wedge.toml
both ccone-mirror $sym/ccone-mirror.toml
both m433 $sym/paper-mirror-433.toml
both m866 $sym/paper-mirror.toml --start @/m433/state.vtu
both m1732 $sym/paper-mirror-1732.toml --start @/m866/state.vtu
both m2449 $sym/paper-mirror-2449.toml --start @/m1732/state.vtu
both m3464 $sym/paper-mirror-3464.toml --start @/m1732/state.vtu
both mirror3464 $sym/paper-mirror-3464.toml --start "$start1732"
both cone866 $sym/paper-mirror.toml
both cone1732 $sym/paper-mirror-1732.toml
both cone3464 $sym/paper-mirror-3464.toml
