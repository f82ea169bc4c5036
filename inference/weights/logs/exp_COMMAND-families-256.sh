#!/bin/bash
# Issue #26 experiment (2026-12-25, 2-core dev VM, the machine otherwise idle): the 2026-12-24
# train_families run (exp_COMMAND-families.sh) with 256-point training subsets instead of 512,
# so that the 60 minutes hold about twice the epochs (that run was still improving at its
# last, 77th, epoch), and the learning rate halved every 40 epochs instead of 20 to match.
# Same datasets (made by exp_COMMAND-families.sh). Validation sets only; never scored on a
# test set: not shipped. Per-epoch log: train_log-exp-families-256.csv.
set -e
cd /work/main
B=build/inference
O=/work/out/fam
t0=$SECONDS
$B/echosight-train-seg --data $O/data-train --out $O/seg-fam256 --preset cpu --skip 2 --variants partial \
  --epochs 400 --batch 16 --lr 2e-3 --lr-halve-every 40 --train-points 256 --seed 1 --threads 2 \
  --time-limit-min 60 --recalibrate-bn --adjust-logits > $O/train256.log 2>&1
echo "trained and recalibrated in $((SECONDS - t0)) s"
for w in $O/seg-fam256/best.esw $O/seg-fam256/recalibrated.esw; do
  n=seg-fam256-$(basename $w .esw)
  $B/echosight-eval-seg --weights $w --data $O/val-heldout-8 --out $O/eval-$n-val-heldout-8 > $O/eval-$n-val-heldout-8.log 2>&1
  echo "$n on val-heldout-8: $(tail -1 $O/eval-$n-val-heldout-8.log)"
done
echo "all in $((SECONDS - t0)) s"
