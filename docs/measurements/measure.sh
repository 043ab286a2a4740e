#!/usr/bin/env bash
# Reproduces the README's small measured tables and writes their raw output here:
#   newton/rh33|rh50|rh100/{gauss-newton,newton}/summary.json   (the Newton-section table)
#   ccone/{gauss-newton,newton}/summary.json, rim.json          (configs/ccone.toml, R/h = 866)
#   iterations.md, iterations.csv                                (bench --converge: the
#       iterations-against-thickness table; minutes, CG at R/h = 100 alone ~5 min)
#   ccone-forces/F=<force>/summary.json, rim.json                (the c-cone force table)
#   paper-dcone/summary.json, rim.json, profile.csv, convergence.csv
#       (configs/dcone-paper.toml, the paper's figure 1 sheet: 13–40 min on 2 cores)
# Usage: docs/measurements/measure.sh [small|iterations|forces|paper|all] (default small), from the
# repository root, after `cargo build --release`. THINSHEET=path overrides the binary.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${THINSHEET:-${CARGO_TARGET_DIR:-target}/release/thinsheet}"
here=docs/measurements
what="${1:-small}"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT

# keep DIR: copy a run directory's small JSON outputs here (not state.vtu or figures).
keep() { mkdir -p "$here/$2"; cp "$1"/summary.json "$here/$2/"; [ -f "$1/rim.json" ] && cp "$1/rim.json" "$here/$2/" || true; }

if [ "$what" = small ] || [ "$what" = all ]; then
  for h in 0.03 0.02 0.01; do
    r=$(awk "BEGIN{printf \"%.0f\", 1/$h}")
    sed "s/^thickness = 0.03/thickness = $h/" configs/dcone.toml > "$tmp/dcone-$r.toml"
    "$bin" run "$tmp/dcone-$r.toml" --out "$tmp/gn-$r" --quiet --method lbfgs --preconditioner gauss-newton
    "$bin" run "$tmp/dcone-$r.toml" --out "$tmp/nt-$r" --quiet --method newton
    keep "$tmp/gn-$r" "newton/rh$r/gauss-newton"; keep "$tmp/nt-$r" "newton/rh$r/newton"
  done
  "$bin" run configs/ccone.toml --out "$tmp/cc-gn" --quiet
  "$bin" run configs/ccone.toml --out "$tmp/cc-nt" --quiet --method newton
  keep "$tmp/cc-gn" ccone/gauss-newton; keep "$tmp/cc-nt" ccone/newton
fi
if [ "$what" = iterations ] || [ "$what" = all ]; then
  "$bin" bench --converge 0.03,0.02,0.01 | tee "$here/iterations.md"
  # The markdown table as CSV (the rows that start with a number).
  { echo "r_over_h,method,converged,iterations,evaluations,seconds,energy"
    grep -E '^[|] [0-9]' "$here/iterations.md" | tr -d ' ' | sed 's/^[|]//; s/[|]$//; s/[|]/,/g'; } > "$here/iterations.csv"
fi
if [ "$what" = forces ] || [ "$what" = all ]; then
  # configs/ccone.toml at the table's forces, each from the regular cone, its own solver
  # (L-BFGS + Gauss–Newton); a buckled c-cone exits 0 too (its analysis warns).
  for f in 2.5e-9 5e-9 6.5e-9 7.5e-9 8.5e-9; do
    sed "s/^force = 5e-9/force = $f/" configs/ccone.toml > "$tmp/ccone-$f.toml"
    "$bin" run "$tmp/ccone-$f.toml" --out "$tmp/cf-$f" --quiet || echo "F = $f: exit $?"
    keep "$tmp/cf-$f" "ccone-forces/F$f"
  done
fi
if [ "$what" = paper ] || [ "$what" = all ]; then
  "$bin" run configs/dcone-paper.toml --out "$tmp/paper" --quiet
  keep "$tmp/paper" paper-dcone
  cp "$tmp/paper/profile.csv" "$tmp/paper/convergence.csv" "$here/paper-dcone/"
fi
