#!/usr/bin/env bash
# The committed code ("final": the pool and the kept assembly buffers) on the same runs,
# and HEAD's Newton again beside it to see the machine's drift.
cd /work/main
/usr/bin/time -v /work/bin/final run configs/dcone-paper.toml --out /work/exp/full/lbfgs-final --quiet > /work/exp/full/lbfgs-final.time 2>&1
/usr/bin/time -v /work/bin/final run configs/dcone-paper.toml --method newton --out /work/exp/full/newton-final --quiet > /work/exp/full/newton-final.time 2>&1
/usr/bin/time -v /work/bin/head run configs/dcone-paper.toml --method newton --out /work/exp/full/newton-head2 --quiet > /work/exp/full/newton-head2.time 2>&1
echo done > /work/exp/full/DONE2
