#!/bin/bash
# Issue #26 experiment (2026-12-24, 2-core dev VM, the machine otherwise idle): a fresh
# segmentation model trained 60 minutes on the train_families mix (36 of the 48 airplane
# families, every part kind), scored on a validation set of the 12 held-out families (seed 8).
# Never scored on a test set: not shipped. Per-epoch log: train_log-exp-families.csv.
set -e
cd /work/main
B=build/inference
O=/work/out/fam
$B/echosight-seg-dataset --airplanes train_families --seed 1 --count 1000 --out $O/data-train
$B/echosight-seg-dataset --airplanes held_out_families --seed 8 --count 200 --out $O/val-heldout-8
# (frozen, not scored yet: the test set for the model that ships from this)
$B/echosight-seg-dataset --airplanes held_out_families --seed 7 --count 300 --out $O/test-heldout-7
t0=$SECONDS
$B/echosight-train-seg --data $O/data-train --out $O/seg-fam --preset cpu --skip 2 --variants partial \
  --epochs 200 --batch 16 --lr 2e-3 --lr-halve-every 20 --train-points 512 --seed 1 --threads 2 \
  --time-limit-min 60 > $O/train.log 2>&1       # 77 epochs, 3582 s
$B/echosight-train-seg --data $O/data-train --out $O/seg-fam-cal --init $O/seg-fam/best.esw \
  --preset cpu --skip 2 --variants partial --epochs 0 --recalibrate-bn --adjust-logits --threads 2 \
  > $O/cal.log 2>&1                             # alpha 0 chosen on data-train's val split
for w in inference/weights/pointnet_seg_cpu.esw $O/seg-fam/best.esw $O/seg-fam-cal/recalibrated.esw; do
  n=$(basename $(dirname $w))-$(basename $w .esw)
  $B/echosight-eval-seg --weights $w --data $O/val-heldout-8 --out $O/eval-$n-val-heldout-8
done
