#!/usr/bin/env bash
# Reproduces the README's small measured tables and writes their raw output here:
#   newton/rh33|rh50|rh100/{gauss-newton,newton}/summary.json   (the Newton-section table)
#   newton/default-dcone/summary.json   (Newton on the main job's scene)
#   ccone/{gauss-newton,newton}/summary.json, rim.json          (configs/ccone.toml, R/h = 866)
#   iterations.md, iterations.csv                                (bench --converge: the
#       iterations-against-thickness table; minutes, CG at R/h = 100 alone ~5 min)
#   ccone-forces/F=<force>/summary.json, rim.json                (the c-cone force table)
#   paper-dcone/summary.json, rim.json, profile.csv, convergence.csv
#       (configs/dcone-paper.toml, the paper's figure 1 sheet: 13–40 min on 2 cores)
# The targets below keep summary.json, rim.json, profile.csv, convergence.csv of every run
# (and scene.toml where the scene is a modified copy):
#   sectors/{dcone-one-sector,dcone-sectors6,dcone-sectors12,dcone-width0.3,
#            ccone-one-sector,ccone-sectors8}/  (`analyze --sectors K` / `--sector-width W`
#       on the relaxed small d-cone and configs/ccone.toml; seconds)
#   ccone-small/rings{24,36,48,64}/, ccone-small/F3.4e-6-rings24/{gauss-newton,diagonal}/
#       (configs/ccone-small.toml refined, and the bistable force on 24 rings; seconds)
#   standoff/{dcone,dcone-default,dcone-thin}/{auto,halved}{,-held}/   (container.wall =
#       C_p/2^9 and initial.gap = s/2 against the automatic wall, each at the nominal and
#       at the held effective deflection, loading.hold = "effective"; dcone-thin ~1 min a run)
#   symmetry-small/{whole,mirror}/               (configs/dcone.toml, whole sheet and
#       [lattice] symmetry = "mirror", L-BFGS + Gauss–Newton; seconds)
#   gpu-small/fire-dcone-summary.json, gpu-small/builtins.txt   (lavapipe: FIRE on the device
#       for configs/dcone.toml — host_device_syncs — and the built-ins' ulp errors as
#       tests/gpu_consistency.rs prints them; WGPU_BACKEND=vulkan; half a minute)
#   bench/memcpy.txt   (the memory floor's bandwidth: a 512 MiB memcpy; seconds)
#   fits-by-subset.txt (the README's intermediate fits from the committed study tables)
#   newton/ccone-1.14Fd/, newton/paper-dcone/   (the Newton table's last two rows:
#       configs/ccone.toml at F = 8.5e-9 from the regular cone, and configs/dcone-paper.toml,
#       both with --method newton, the paper sheet to convergence; 3 + ~6 minutes)
#   newton/paper-{433,1732,3464}/   (configs/dcone-paper.toml at those thicknesses, Newton;
#       the Newton section's thickness table; 5-10 minutes each)
#   stop-when-stable-f32/{fire-dcone,lbfgs-gn-ccone,ccone-reference}/   (anchored f32 on
#       lavapipe with --stop-when-stable 1e-2, FIRE on configs/dcone.toml and L-BFGS +
#       Gauss–Newton on configs/ccone.toml, and the c-cone's f64 CPU reference; the d-cone's
#       reference is gpu-small's FIRE run; a minute)
#   paper-dcone-plain/   (configs/dcone-paper.toml from the plain cone, fold = 0: the two-fold
#       d-cone; L-BFGS + Gauss–Newton, 20–30 minutes)
# Usage: docs/measurements/measure.sh [small|iterations|forces|paper|sectors|ccone-small|
# standoff|symmetry-small|gpu-small|memcpy|fits|newton-large|newton-thickness|newton-configs|stable-f32|paper-plain|all] (default small), from the repository root, after
# `cargo build --release`. THINSHEET=path overrides the binary.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${THINSHEET:-${CARGO_TARGET_DIR:-target}/release/thinsheet}"
here=docs/measurements
what="${1:-small}"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT

# keep DIR: copy a run directory's small JSON outputs here (not state.vtu or figures).
keep() { mkdir -p "$here/$2"; cp "$1"/summary.json "$here/$2/"; [ -f "$1/rim.json" ] && cp "$1/rim.json" "$here/$2/" || true; }
# keepall DIR NAME [SCENE]: the same plus profile.csv and convergence.csv, and SCENE as scene.toml.
keepall() {
  keep "$1" "$2"
  for f in profile.csv convergence.csv; do [ -f "$1/$f" ] && cp "$1/$f" "$here/$2/" || true; done
  [ -n "${3:-}" ] && cp "$3" "$here/$2/scene.toml" || true
}
# resolved FIELD OF RUN: a number from summary.json's "resolved" (e.g. wall_cp, gap).
resolved() { jq -r ".resolved.$1" "$2/summary.json"; }
gnflags=(--quiet --method lbfgs --preconditioner gauss-newton)

if [ "$what" = small ] || [ "$what" = all ]; then
  for h in 0.03 0.02 0.01; do
    r=$(awk "BEGIN{printf \"%.0f\", 1/$h}")
    sed "s/^thickness = 0.03/thickness = $h/" configs/dcone.toml > "$tmp/dcone-$r.toml"
    "$bin" run "$tmp/dcone-$r.toml" --out "$tmp/gn-$r" --quiet --method lbfgs --preconditioner gauss-newton
    "$bin" run "$tmp/dcone-$r.toml" --out "$tmp/nt-$r" --quiet --method newton
    keep "$tmp/gn-$r" "newton/rh$r/gauss-newton"; keep "$tmp/nt-$r" "newton/rh$r/newton"
  done
  "$bin" run configs/dcone-default.toml --out "$tmp/def-nt" --quiet --method newton
  keep "$tmp/def-nt" newton/default-dcone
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
if [ "$what" = sectors ] || [ "$what" = all ]; then
  # The small d-cone relaxed once, then analyzed again over several sectors and a wider
  # sector (analyze rewrites rim.json and profile.csv in the run directory: kept after each);
  # configs/ccone.toml (R/h = 866) over eight sectors.
  "$bin" run configs/dcone.toml --out "$tmp/sec" --quiet
  keepall "$tmp/sec" sectors/dcone-one-sector
  for k in 6 12; do
    "$bin" analyze "$tmp/sec" --sectors $k; keepall "$tmp/sec" sectors/dcone-sectors$k
  done
  "$bin" analyze "$tmp/sec" --sector-width 0.3; keepall "$tmp/sec" sectors/dcone-width0.3
  "$bin" run configs/ccone.toml --out "$tmp/sec-cc" --quiet
  keepall "$tmp/sec-cc" sectors/ccone-one-sector
  "$bin" analyze "$tmp/sec-cc" --sectors 8; keepall "$tmp/sec-cc" sectors/ccone-sectors8
  # The orientation scan: 72 sectors 5° apart (sector_ratios, sector_c_rr, sector_c_tt).
  "$bin" analyze "$tmp/sec-cc" --sectors 72; keep "$tmp/sec-cc" sectors/ccone-orientation72
  # configs/ccone-small.toml without its rim density region (a uniform lattice), refined:
  # 12 sectors 30° apart alternate between the two orientations, along and across a row.
  for n in 36 72 108; do
    d=sectors/ccone-small-uniform-rings$n; mkdir -p "$here/$d"
    sed -e "s/^rings = 36/rings = $n/" -e '/^\[\[lattice.density\]\]/,/^s = -0.006/d' \
      configs/ccone-small.toml > "$here/$d/scene.toml"
    "$bin" run "$here/$d/scene.toml" --out "$tmp/ccu-$n" --quiet
    "$bin" analyze "$tmp/ccu-$n" --sectors 12; keep "$tmp/ccu-$n" "$d"
  done
fi
if [ "$what" = ccone-small ] || [ "$what" = all ]; then
  # configs/ccone-small.toml (36 rings) and copies with rings changed; the scene's solver
  # (L-BFGS + Gauss–Newton). Then F = 3.4e-6 on 24 rings with Gauss–Newton and diagonal L-BFGS.
  for n in 24 36 48 64; do
    if [ $n = 36 ]; then scene=configs/ccone-small.toml; else
      scene="$tmp/ccone-small-$n.toml"; sed "s/^rings = 36/rings = $n/" configs/ccone-small.toml > "$scene"; fi
    "$bin" run "$scene" --out "$tmp/ccs-$n" --quiet
    if [ $n = 36 ]; then keepall "$tmp/ccs-$n" ccone-small/rings$n; else keepall "$tmp/ccs-$n" ccone-small/rings$n "$scene"; fi
  done
  sed "s/^rings = 36/rings = 24/; s/^force = 2e-6/force = 3.4e-6/" configs/ccone-small.toml > "$tmp/ccs-bi.toml"
  "$bin" run "$tmp/ccs-bi.toml" --out "$tmp/ccs-bi-gn" --quiet || echo "F = 3.4e-6, Gauss–Newton: exit $?"
  "$bin" run "$tmp/ccs-bi.toml" --out "$tmp/ccs-bi-dg" --quiet --preconditioner diagonal || echo "F = 3.4e-6, diagonal: exit $?"
  keepall "$tmp/ccs-bi-gn" ccone-small/F3.4e-6-rings24/gauss-newton "$tmp/ccs-bi.toml"
  keepall "$tmp/ccs-bi-dg" ccone-small/F3.4e-6-rings24/diagonal "$tmp/ccs-bi.toml"
fi
if [ "$what" = standoff ] || [ "$what" = all ]; then
  # Each scene with the automatic wall, then a copy with the stand-off halved: container.wall =
  # C_p/2^9 and initial.gap = s/2, C_p and s (= the automatic gap) read from the first run's
  # summary.json. L-BFGS + Gauss–Newton for all four.
  for sc in dcone dcone-default dcone-thin; do
    "$bin" run configs/$sc.toml --out "$tmp/so-$sc-auto" "${gnflags[@]}"
    keepall "$tmp/so-$sc-auto" standoff/$sc/auto
    cp=$(awk -v c="$(resolved wall_cp "$tmp/so-$sc-auto")" 'BEGIN{printf "%.17g", c/512}')
    gap=$(awk -v g="$(resolved gap "$tmp/so-$sc-auto")" 'BEGIN{printf "%.17g", g/2}')
    grep -v '^wall = ' configs/$sc.toml | sed "/^\[container\]/a wall = $cp
/^\[initial\]/a gap = $gap" > "$tmp/so-$sc-half.toml"
    "$bin" run "$tmp/so-$sc-half.toml" --out "$tmp/so-$sc-half" "${gnflags[@]}"
    keepall "$tmp/so-$sc-half" standoff/$sc/halved "$tmp/so-$sc-half.toml"
    # Both again holding the effective deflection (loading.hold = "effective"): the centre
    # stands εR above the ring's reaction, whatever the cushion.
    for w in auto half; do
      src=configs/$sc.toml; [ $w = half ] && src="$tmp/so-$sc-half.toml"
      sed 's/^deflection = 0.1$/deflection = 0.1\nhold = "effective"/' "$src" > "$tmp/so-$sc-$w-held.toml"
      "$bin" run "$tmp/so-$sc-$w-held.toml" --out "$tmp/so-$sc-$w-held" "${gnflags[@]}"
      keepall "$tmp/so-$sc-$w-held" standoff/$sc/$([ $w = auto ] && echo auto || echo halved)-held "$tmp/so-$sc-$w-held.toml"
    done
  done
fi
if [ "$what" = symmetry-small ] || [ "$what" = all ]; then
  # configs/dcone.toml whole and on its mirror half, L-BFGS + Gauss–Newton, each certified.
  sed '/^kind = "disk"/a symmetry = "mirror"' configs/dcone.toml > "$tmp/dcone-mirror.toml"
  "$bin" run configs/dcone.toml --out "$tmp/sym-whole" "${gnflags[@]}"
  "$bin" run "$tmp/dcone-mirror.toml" --out "$tmp/sym-mirror" "${gnflags[@]}"
  keepall "$tmp/sym-whole" symmetry-small/whole
  keepall "$tmp/sym-mirror" symmetry-small/mirror "$tmp/dcone-mirror.toml"
fi
if [ "$what" = gpu-small ] || [ "$what" = all ]; then
  export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
  "$bin" run configs/dcone.toml --backend gpu --method fire --precision f64 --no-certify --out "$tmp/gpu-fire" --quiet
  mkdir -p "$here/gpu-small"; cp "$tmp/gpu-fire/summary.json" "$here/gpu-small/fire-dcone-summary.json"
  { echo "# cargo test --release --test gpu_consistency builtins -- --nocapture --test-threads 1"
    cargo test --release --test gpu_consistency builtins -- --nocapture --test-threads 1 2>&1 | grep -v '^ *Running\|Finished\|Compiling'
  } > "$here/gpu-small/builtins.txt"
fi
if [ "$what" = memcpy ] || [ "$what" = all ]; then
  { echo "# python3 docs/measurements/memcpy.py"; python3 "$here/memcpy.py"; } > "$here/bench/memcpy.txt"
fi
if [ "$what" = fits ] || [ "$what" = all ]; then
  python3 "$here/fits-by-subset.py" > "$here/fits-by-subset.txt"
fi
if [ "$what" = newton-large ] || [ "$what" = all ]; then
  sed 's/^force = 5e-9/force = 8.5e-9/' configs/ccone.toml > "$tmp/ccone-8.5e-9.toml"
  "$bin" run "$tmp/ccone-8.5e-9.toml" --out "$tmp/nt-cc" --quiet --method newton
  keepall "$tmp/nt-cc" newton/ccone-1.14Fd "$tmp/ccone-8.5e-9.toml"
  "$bin" run configs/dcone-paper.toml --out "$tmp/nt-paper" --quiet --method newton --max-iters 1000 || true
  keepall "$tmp/nt-paper" newton/paper-dcone
fi
if [ "$what" = newton-thickness ] || [ "$what" = all ]; then
  # The paper lattice at R/h = 433, 1732, 3464 with Newton (the Newton section's thickness
  # table; 866 is newton-large's paper-dcone). 4-10 minutes each on 2 cores.
  for r in 433 1732 3464; do
    h=$(awk "BEGIN{printf \"%.10f\", 1/$r}")
    sed "s/^thickness = 0.0011547   # R\/866/thickness = $h   # R\/$r/" configs/dcone-paper.toml > "$tmp/paper-$r.toml"
    "$bin" run "$tmp/paper-$r.toml" --out "$tmp/nt-paper-$r" --quiet --method newton --max-iters 1000 || true
    keepall "$tmp/nt-paper-$r" "newton/paper-$r" "$tmp/paper-$r.toml"
  done
fi
if [ "$what" = newton-configs ] || [ "$what" = all ]; then
  # Every shipped config not measured elsewhere, with Newton and with L-BFGS + Gauss–Newton
  # (the README's "every shipped config" table). Under a minute each on 2 cores.
  for c in ccone-small cylinder dcone-force dcone-thin plate; do
    "$bin" run "configs/$c.toml" --out "$tmp/nt-$c" --quiet --method newton || true
    keep "$tmp/nt-$c" "newton/configs/$c-newton"
    "$bin" run "configs/$c.toml" --out "$tmp/gn-$c" "${gnflags[@]}" || true
    keep "$tmp/gn-$c" "newton/configs/$c-lbfgs-gn"
  done
fi
if [ "$what" = stable-f32 ] || [ "$what" = all ]; then
  export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
  "$bin" run configs/dcone.toml --backend gpu --precision f32 --method fire --stop-when-stable 1e-2 --no-certify --out "$tmp/sf-fire" --quiet
  keep "$tmp/sf-fire" stop-when-stable-f32/fire-dcone
  "$bin" run configs/ccone.toml --backend gpu --precision f32 "${gnflags[@]}" --stop-when-stable 1e-2 --no-certify --out "$tmp/sf-cc"
  keep "$tmp/sf-cc" stop-when-stable-f32/lbfgs-gn-ccone
  "$bin" run configs/ccone.toml "${gnflags[@]}" --no-certify --out "$tmp/sf-ref"
  keep "$tmp/sf-ref" stop-when-stable-f32/ccone-reference
fi
if [ "$what" = paper-plain ] || [ "$what" = all ]; then
  sed 's/^fold = 0.2/fold = 0.0/' configs/dcone-paper.toml > "$tmp/paper-plain.toml"
  "$bin" run "$tmp/paper-plain.toml" --out "$tmp/paper-plain" --quiet
  keepall "$tmp/paper-plain" paper-dcone-plain "$tmp/paper-plain.toml"
fi
