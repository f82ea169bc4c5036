#!/bin/bash
# Issue #26 item 2 (2026-12-25, 2-core dev VM, the machine otherwise idle): the gain of the
# augmentation for sweep gaps and floating echoes (inference/dataset/seg_augment.h). The
# centroid + scan run of exp_COMMAND-scan-centroid-train.sh, the same recipe, data, trainer and
# 60 minutes, with half the samples losing a 0.2-wide slab and 3 % of every sample's points
# replaced by floating echoes (both set before the run, not tuned: 0.2 is about three times the
# widest strip the scans leave in one cloud of ten, scripts/seg-cloud-stats; 3 % is above what
# the evidence map leaves in turbid water, docs/accuracy.md). Scored by
# exp_COMMAND-fault-eval.sh on validation sets only. Per-epoch log:
# train_log-exp-scan-centroid-augment.csv.
set -e
cd /work/main
B=build/inference
F=/work/out/fam
O=/work/out/scan
t0=$SECONDS
$B/echosight-train-seg --data $F/data-train --data $O/data-train-1-scan --out $O/seg-scan-centroid-aug \
  --preset cpu --skip 2 --variants partial --epochs 400 --batch 16 --lr 2e-3 --lr-halve-every 40 \
  --train-points 256 --seed 1 --threads 2 --time-limit-min 60 --recalibrate-bn --adjust-logits \
  --gap-prob 0.5 --gap-width 0.2 --outliers 0.03 \
  > $O/train-scan-centroid-aug.log 2>&1
echo "trained and recalibrated in $((SECONDS - t0)) s"
