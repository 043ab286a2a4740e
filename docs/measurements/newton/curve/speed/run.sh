#!/bin/bash
# The mirror half against the whole sheet at R/h = 3464 from the whole sheet's 1732 minimum,
# Newton, back to back (README, symmetric reductions: the issue-13 speed table).
# From the repository root: bash docs/measurements/newton/curve/speed/run.sh START1732 OUT (START1732: the whole sheet's 1732 minimum).
set -u
b=target/release/thinsheet; s=${1:?START1732}; o=${2:?OUT}
mkdir -p $o
for n in mirror1 whole mirror2; do
  case $n in whole) sc=docs/measurements/newton/paper-3464/scene.toml;; *) sc=docs/measurements/symmetry/paper-mirror-3464.toml;; esac
  $b run $sc --method newton --quiet --out $o/$n --start $s > $o/$n.log 2>&1
  jq -r --arg n $n '"\($n) it \(.iterations) s \(.wall_seconds) relax \(.wall_seconds - .certificate.seconds) E \(.energy_total) curve \(.preconditioner.curve_steps) \(.certificate.stability)"' $o/$n/summary.json >> $o/results.txt
done
