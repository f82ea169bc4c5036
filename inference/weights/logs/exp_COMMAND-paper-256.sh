#!/bin/bash
# Issue #26 experiment (2026-12-25, 2-core dev VM): is the network's width the limit? The paper
# preset (the original PointNet's widths, 3.7x the cpu preset's multiply-adds) with skip 2, on the
# 256-point recipe of exp_COMMAND-families-256.sh (same datasets), the learning rate halved every
# 12 epochs for the ~50 epochs 60 minutes hold. The machine was not quiet for all of it:
# epochs 1-10 took 74-168 s beside builds, tests and simulated scans (64-75 s when quiet), so
# it trained 41 epochs. Validation sets only; never scored on a test set: not shipped.
# Per-epoch log: train_log-exp-paper-256.csv.
set -e
cd /work/main
B=build/inference
O=/work/out/fam
t0=$SECONDS
$B/echosight-train-seg --data $O/data-train --out $O/seg-paper256 --preset paper --skip 2 --variants partial \
  --epochs 400 --batch 16 --lr 2e-3 --lr-halve-every 12 --train-points 256 --seed 1 --threads 2 \
  --time-limit-min 60 --recalibrate-bn --adjust-logits > $O/train-paper256.log 2>&1   # 41 epochs, 3561 s
echo "trained and recalibrated in $((SECONDS - t0)) s"
for w in $O/seg-paper256/best.esw $O/seg-paper256/recalibrated.esw; do
  n=seg-paper256-$(basename $w .esw)
  $B/echosight-eval-seg --weights $w --data $O/val-heldout-8 --out $O/eval-$n-val-heldout-8
done
$B/echosight-eval-seg --weights $O/seg-paper256/recalibrated.esw --data /work/out/scan/val-heldout-8-scan \
  --out /work/out/scan/eval-seg-paper256-recalibrated-scan
