#!/usr/bin/env bash
# The paper sheet (configs/dcone-paper.toml) relaxed to convergence, L-BFGS + Gauss–Newton
# (its [solver]) and Newton, by the binary before the change (HEAD, "head") and after it
# ("pool"), one run at a time, with /usr/bin/time -v.
cd /work/main
for v in head pool; do
  bin=/work/bin/$v
  /usr/bin/time -v $bin run configs/dcone-paper.toml --out /work/exp/full/lbfgs-$v --quiet > /work/exp/full/lbfgs-$v.time 2>&1
done
for v in head pool; do
  bin=/work/bin/$v
  /usr/bin/time -v $bin run configs/dcone-paper.toml --method newton --out /work/exp/full/newton-$v --quiet > /work/exp/full/newton-$v.time 2>&1
done
echo done > /work/exp/full/DONE
