#!/bin/bash
# The paper lattice near the thickness where the one-fold d-cone's fold turns onto the
# lattice's mirror line (README, "Model no more than a scene needs"): at R/h = 1900, 2000,
# 2100, 2200 the mirror half (the symmetric state, its whole-sheet certificate) from the
# mirror chain's 1732 state, and the whole sheet from its 1732 minimum (2200 from 2000's).
# From the repository root after `cargo build --release`:
#   bash docs/measurements/symmetry/pitchfork/run.sh OUT M1732 W1732
# M1732: the mirror half's R/h = 1732 state (`thin-end/run.sh`'s m1732), W1732: the whole
# sheet's (`newton/crawl-turn/run.sh`'s s1732). Scenes are the 3464 ones with h changed.
set -uo pipefail
out=${1:?usage: run.sh OUT M1732 W1732}; m1732=${2:?}; w1732=${3:?}
mkdir -p "$out"
bin=${BIN:-target/release/thinsheet}
here=docs/measurements/symmetry/pitchfork
scene() { # kind R/h → a scene file in OUT
  local src=docs/measurements/newton/paper-3464/scene.toml f="$out/$1-$2.toml"
  [ "$1" = mirror ] && src=docs/measurements/symmetry/paper-mirror-3464.toml
  sed "s|^thickness = .*|thickness = $(python3 -c "print(f'{1/$2:.10f}')")   # R/$2|" "$src" > "$f"; echo "$f"
}
run() { # name kind R/h start
  "$bin" run "$(scene "$2" "$3")" --method newton --quiet --out "$out/$1" --max-iters 300 --start "$4" > "$out/$1.log" 2>&1
  mkdir -p "$here/$1"; cp "$out/$1"/{summary.json,rim.json,convergence.csv} "$here/$1/"; cp "$out/$1.log" "$here/$1/run.log"
}
for rh in 1900 2000 2100 2200; do
  run m$rh mirror $rh "$m1732"
  "$bin" eval "$(scene whole $rh)" --state "$out/m$rh/state.vtu" --certify --json > "$here/m$rh/certificate-whole.json"
done
run m2100b mirror 2100 "$out/m2000/state.vtu"
run m2100c mirror 2100 "$out/m2000/state.vtu"   # again, with state.vtu's unstable_mode (mode-largest-points.csv from it)
for rh in 2050 2150; do run m$rh mirror $rh "$out/m2000/state.vtu"; done
for rh in 1900 2000 2100; do run w$rh whole $rh "$w1732"; done
run w2200 whole 2200 "$out/w2000/state.vtu"
