#!/bin/bash
# The paper lattice's thin end on the mirror half, Newton (README, "Model no more than a
# scene needs"): (1) a chain on the mirror half from the one-fold cone at R/h = 433 through
# 866, 1732 (and 2449) to 3464, each from the state of the one before (`run --start`);
# (2) R/h = 3464 from the whole sheet's R/h = 1732 minimum, on the whole sheet and on the
# mirror half, twice each, back to back, for the speed ratio; (3) R/h = 3464 on the mirror
# half from the cone, which ends in another symmetric state. From the repository root
# after `cargo build --release`: `bash docs/measurements/symmetry/thin-end/run.sh OUT
# START1732` (START1732: the whole sheet's R/h = 1732 minimum, e.g. the state of
# `docs/measurements/newton/crawl-turn/run.sh`'s s1732; BIN= another binary). Summaries,
# rim values, convergence tables and logs are copied next to this script; OUT keeps the
# states. `fold.py STATE…` reads the fold's angle and the mirror asymmetry of a state.
set -uo pipefail
out=${1:?usage: run.sh OUT START1732}; start1732=${2:?usage: run.sh OUT START1732}
mkdir -p "$out"
bin=${BIN:-target/release/thinsheet}
here=docs/measurements/symmetry/thin-end
sym=docs/measurements/symmetry
run() { # name scene [run args…]
  local n=$1 scene=$2; shift 2
  /usr/bin/time -f "%e s wall, %M kB peak" "$bin" run "$scene" --method newton --quiet --out "$out/$n" \
    --max-iters 400 "$@" > "$out/$n.log" 2>&1
  mkdir -p "$here/$n"; cp "$out/$n"/{summary.json,convergence.csv,rim.json} "$out/$n.log" "$here/$n/" 2>/dev/null
  jq -r --arg n "$n" '"\($n) it \(.iterations) s \(.wall_seconds|floor) E \(.energy_total) \(.certificate.stability // "-") λ_min \(.certificate.lowest_eigenvalues[0] // "-") \(.status)"' "$out/$n/summary.json"
}
run m433 $sym/paper-mirror-433.toml
run m866 $sym/paper-mirror.toml --start "$out/m433/state.vtu"
run m1732 $sym/paper-mirror-1732.toml --start "$out/m866/state.vtu"
run m2449 $sym/paper-mirror-2449.toml --start "$out/m1732/state.vtu"
run m3464 $sym/paper-mirror-3464.toml --start "$out/m1732/state.vtu"
for k in 1 2; do
  run whole$k docs/measurements/newton/paper-3464/scene.toml --start "$start1732"
  run mirror$k $sym/paper-mirror-3464.toml --start "$start1732"
done
run whole2449 $here/paper-2449.toml --start "$start1732"
run cone3464 $sym/paper-mirror-3464.toml
