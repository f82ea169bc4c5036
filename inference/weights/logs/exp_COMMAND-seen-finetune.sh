#!/bin/bash
# Issue #26 experiment: does training on the seen layout mix carry to the unseen one? Scored on
# validation sets (seed 8), never on the frozen seed-7 test sets.
set -e
cd /work/main
B=build/inference
O=/work/out/seg-exp
mkdir -p $O
t0=$SECONDS
$B/echosight-train-seg --data $O/data-seen-2 --out $O/ft-seen --init inference/weights/pointnet_seg_cpu.esw \
  --preset cpu --skip 2 --variants partial --epochs 200 --batch 16 --lr 1e-3 --lr-halve-every 10 \
  --train-points 512 --seed 1 --threads 2 --time-limit-min 20 > $O/train-ft-seen.log 2>&1
$B/echosight-train-seg --data $O/data-seen-2 --out $O/ft-seen-cal --init $O/ft-seen/best.esw \
  --preset cpu --skip 2 --variants partial --epochs 0 --recalibrate-bn --adjust-logits --threads 2 > $O/cal.log 2>&1
echo "trained in $((SECONDS - t0)) s"
for w in inference/weights/pointnet_seg_cpu.esw $O/ft-seen-cal/recalibrated.esw; do
  n=$(basename $(dirname $w))
  for v in val-unseen-8 val-classic-8; do
    $B/echosight-eval-seg --weights $w --data $O/$v --out $O/eval-$n-$v > $O/eval-$n-$v.log 2>&1
    echo "$n on $v: $(tail -1 $O/eval-$n-$v.log)"
  done
done
echo "all in $((SECONDS - t0)) s"
