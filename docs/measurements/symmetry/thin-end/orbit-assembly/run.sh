#!/bin/bash
cd /work/main
out=/tmp/otime; S=docs/measurements/symmetry; st=/tmp/ct2/s1732/state.vtu
run() { n=$1; bin=$2; scene=$3
  /usr/bin/time -f "%e s wall, %M kB peak" $bin run $scene --method newton --quiet --out $out/$n --max-iters 400 --start $st > $out/$n.log 2>&1
  echo "$n $(jq -c '[.iterations, .wall_seconds, .energy_total, .preconditioner.assembly_seconds, .preconditioner.factor_seconds, .certificate.seconds]' $out/$n/summary.json) relax $(tail -1 $out/$n/convergence.csv | cut -d, -f3)" >> $out/table.txt
}
date >> $out/table.txt
run whole /tmp/ts-orbit docs/measurements/newton/paper-3464/scene.toml
run mirror-orbit1 /tmp/ts-orbit $S/paper-mirror-3464.toml
run mirror-before /tmp/ts-clean $S/paper-mirror-3464.toml
run mirror-orbit2 /tmp/ts-orbit $S/paper-mirror-3464.toml
date >> $out/table.txt
echo done >> $out/table.txt
