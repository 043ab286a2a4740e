#!/bin/bash
# The whole paper lattice started from a thinner-by-two minimum symmetrized
# (`run --symmetrize-start`), 2026-12-22, the 2-core EPYC, two runs beside each other (so only
# iteration counts compare). START is the directory of crawl-turn/run.sh's chain (its
# s866/ and s1732/ hold the 866 and 1732 minima); OUT a scratch directory.
#   bash run.sh START OUT
set -e
cd "$(dirname "$0")/../../../.."
start=$1; out=$2; bin=${BIN:-target/release/thinsheet}
n=docs/measurements/newton
# 3464 from 1732's minimum symmetrized: the symmetric branch, the minimum (25 iterations).
$bin run $n/paper-3464/scene.toml --method newton --quiet --out $out/3464-from-1732-symmetrized \
  --start $start/s1732/state.vtu --symmetrize-start
# 1732 from 866's minimum symmetrized: a wrong call, the symmetric saddle left (46 against 32).
$bin run $n/paper-1732/scene.toml --method newton --quiet --out $out/1732-from-866-symmetrized \
  --start $start/s866/state.vtu --symmetrize-start
# Before the curve on symmetric whole sheets (main at 4ffe011, no --symmetrize-start yet): one
# iteration of the mirror half symmetrizes the start, then the whole sheet (41 + 1).
# $bin run docs/measurements/symmetry/paper-mirror-3464.toml --method newton --quiet --out $out/sym1 \
#   --start $start/s1732/state.vtu --max-iters 1
# $bin run $n/paper-3464/scene.toml --method newton --quiet --out $out/3464-no-curve-after-one-half-step \
#   --start $out/sym1/state.vtu
