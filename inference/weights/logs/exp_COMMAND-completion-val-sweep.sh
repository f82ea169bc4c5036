#!/bin/bash
# Issue #26 item 3 (2026-12-25, 2-core dev VM, niced beside a segmentation training run): the
# completion worker's back-projection and fusion settings chosen again, on the validation split
# (200 samples of 100 objects) of the shipped weights' dataset, where they had been chosen on the
# first 60-100 test samples (docs/completion.md "Choosing the settings on validation").
# Each run also scores the input and mirror baselines; the shipped weights throughout.
cd /work/main
B=build/inference
D=/work/out/completion-data
E=/work/out/cmp-val
mkdir -p $E
[ -f $D/val.escmp ] ||
  $B/echosight-completion-dataset --out $D --seed 1 --count 1000 --size 128 --quiet
run() {
  local name=$1
  shift
  [ -f $E/$name/metrics.json ] ||
    $B/echosight-eval-completion --weights inference/weights/mvpcc_cpu.esw --data $D --split val \
      --out $E/$name --quiet "$@" > $E/$name.log 2>&1
  echo "$name: $(tail -1 $E/$name.log)"
}
run defaults
for g in 0.05 0.07 0.15; do run gap-$g --symmetry-gap $g; done
for t in 0 2; do run tolerance-$t --symmetry-tolerance $t; done
run threshold-0.43 --threshold 0.43
run erosion-2 --erosion 2
run candidates-3 --symmetry-candidates 3
run no-view-consistency --no-view-consistency
