#!/bin/bash
# small.sh TAG [BIN]: Newton iterations on the small scenes (the environment passes through to BIN)
cd /work/main
bin=${2:-/work/target-exp/release/thinsheet}
o=/work/runs/small/$1; mkdir -p $o
for h in 0.03 0.02 0.01; do r=$(awk "BEGIN{printf \"%.0f\", 1/$h}"); sed "s/^thickness = 0.03/thickness = $h/" configs/dcone.toml > $o/dcone-$r.toml; done
for s in $o/dcone-33.toml $o/dcone-50.toml $o/dcone-100.toml configs/dcone-default.toml configs/ccone.toml configs/ccone-small.toml configs/cylinder.toml configs/dcone-force.toml configs/dcone-thin.toml configs/plate.toml; do
  n=$(basename $s .toml)
  $bin run $s --out $o/$n --quiet --method newton >/dev/null 2>&1
  echo "$n $(jq -c '[.iterations, .energy_total, (.pattern_turns|length), .certificate.stability]' $o/$n/summary.json)" >> $o/results.txt
done
