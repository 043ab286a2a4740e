#!/bin/bash
# chain.sh NAME LOOSE R/h... : from 1732's minimum through each R/h; all but the last at force_tol LOOSE
set -uo pipefail
name=$1; loose=$2; shift 2
bin=/work/main/target/release/thinsheet
src=/work/main/docs/measurements/newton/paper-3464/scene.toml
d=/work/runs/path/$name; mkdir -p $d
prev=/work/runs/base/s1732/state.vtu
n=$#; i=0; total=0
for rh in "$@"; do
  i=$((i+1))
  h=$(python3 -c "print(1.0/$rh)")
  tol=$([ $i -eq $n ] && echo 1e-6 || echo $loose)
  sed -e "s/^thickness = .*/thickness = $h/" -e "s/^method = .*/method = \"newton\"\nforce_tol = $tol\nrms_tol = $(python3 -c "print($tol/10)")/" $src | grep -v "^preconditioner" > $d/s$rh.toml
  cert=$([ $i -eq $n ] && echo "" || echo --no-certify)
  $bin run $d/s$rh.toml --method newton --quiet --out $d/r$rh --start $prev --max-iters 200 $cert > $d/r$rh.log 2>&1
  it=$(jq .iterations $d/r$rh/summary.json); total=$((total+it))
  echo "$rh tol $tol it $it total $total E $(jq .energy_total $d/r$rh/summary.json) turns $(jq -c '[.pattern_turns[]?.kept_degrees]' $d/r$rh/summary.json) gn $(jq .preconditioner.gauss_newton_steps $d/r$rh/summary.json) $(jq -r '.certificate.stability // "-"' $d/r$rh/summary.json) $(jq -r .status $d/r$rh/summary.json)" >> $d/results.txt
  prev=$d/r$rh/state.vtu
done
