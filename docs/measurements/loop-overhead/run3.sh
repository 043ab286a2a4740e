#!/usr/bin/env bash
# HEAD and the committed code interleaved (head, final, head, final, ...), the paper sheet's
# first 300 L-BFGS + Gauss–Newton iterations each, so that the machine's drift falls on both.
cd /work/main
for k in 1 2 3; do
  for v in head final; do
    /usr/bin/time -v /work/bin/$v run configs/dcone-paper.toml --out /work/exp/full/i300-$v-$k --max-iters 300 --quiet --no-certify > /work/exp/full/i300-$v-$k.time 2>&1
  done
done
echo done > /work/exp/full/DONE3
