#!/bin/bash
# Issue #26 item 2 (2026-12-25, 2-core dev VM, the machine otherwise idle): the like-for-like
# baseline for exp_COMMAND-scan-centroid-train.sh. The same 256-point train_families recipe and
# the same trainer (keeps freed memory for reuse, training/malloc_tuning.h) on the centroid
# clouds alone, 60 minutes, so that the gain of the scan clouds is measured with nothing else
# changed. Scored on the same three validation sets; never on a test set.
# Per-epoch log: train_log-exp-centroid-fast-baseline.csv.
set -e
cd /work/main
B=build/inference
F=/work/out/fam
O=/work/out/scan
t0=$SECONDS
$B/echosight-train-seg --data $F/data-train --out $O/seg-centroid-fast \
  --preset cpu --skip 2 --variants partial --epochs 400 --batch 16 --lr 2e-3 --lr-halve-every 40 \
  --train-points 256 --seed 1 --threads 2 --time-limit-min 60 --recalibrate-bn --adjust-logits \
  > $O/train-centroid-fast.log 2>&1
echo "trained and recalibrated in $((SECONDS - t0)) s"
w=$O/seg-centroid-fast/recalibrated.esw
n=seg-centroid-fast-recalibrated
for d in $F/val-heldout-8 $O/val-heldout-8-scan $O/val-train-1-scan; do
  e=$O/eval-$n-$(basename $d)
  [ -f $e/metrics.json ] || $B/echosight-eval-seg --weights $w --data $d --out $e > $e.log 2>&1
  echo "$n on $(basename $d): $(tail -1 $e.log)"
done
echo "all in $((SECONDS - t0)) s"
