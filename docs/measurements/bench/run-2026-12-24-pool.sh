#!/usr/bin/env bash
# thinsheet bench on the code before (head, bd27997) and after (final) the pool, one after
# the other: CPU evaluations per second, then the factor's orderings with one numeric
# factorization each.
cd /work/main
for v in head final; do
  /work/bin/$v bench --rings 58,150,300 --seconds 2 > /work/exp/bench/evaluations-$v.md 2>&1
done
for v in head final; do
  /work/bin/$v bench --orderings --numeric --rings 58,150,300 > /work/exp/bench/orderings-$v.md 2>&1
done
echo done > /work/exp/bench/DONE
