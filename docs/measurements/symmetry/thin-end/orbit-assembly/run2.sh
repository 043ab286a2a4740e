#!/bin/bash
cd /work/main
out=/tmp/otime; S=docs/measurements/symmetry; st=/tmp/ct2/s1732/state.vtu
run() { n=$1; bin=$2; scene=$3; shift 3
  /usr/bin/time -f "%e s wall, %M kB peak" $bin run $scene --quiet --out $out/$n --max-iters 400 "$@" > $out/$n.log 2>&1
  echo "$n $(jq -c '[.iterations, .wall_seconds, .energy_total, .preconditioner.assembly_seconds, .preconditioner.factor_seconds, .certificate.seconds]' $out/$n/summary.json) relax $(tail -1 $out/$n/convergence.csv | cut -d, -f3)" >> $out/table2.txt
}
date >> $out/table2.txt
run mirror-before2 /tmp/ts-clean $S/paper-mirror-3464.toml --method newton --start $st
run mirror-orbit3 /tmp/ts-orbit $S/paper-mirror-3464.toml --method newton --start $st
for k in 1 2; do
run ccone-whole$k /tmp/ts-orbit configs/ccone.toml
run ccone-wedge-before$k /tmp/ts-clean $S/ccone-wedge.toml
run ccone-wedge-orbit$k /tmp/ts-orbit $S/ccone-wedge.toml
run ccone-wedge-newton-before$k /tmp/ts-clean $S/ccone-wedge.toml --method newton
run ccone-wedge-newton-orbit$k /tmp/ts-orbit $S/ccone-wedge.toml --method newton
done
date >> $out/table2.txt
echo done >> $out/table2.txt
