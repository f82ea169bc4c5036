#!/bin/bash
# Issue #26 item 2 (2026-12-25, 2-core dev VM, the machine otherwise idle): the gain of training
# on scan clouds. The 256-point train_families recipe (exp_COMMAND-families-256.sh) on the
# centroid clouds of its dataset joined with the scan clouds of the same 1000 objects
# (exp_COMMAND-scan-train.sh made the scans): the train splits joined, the val splits joined.
# Scored on the held-out families' validation objects, as centroid clouds and as scan clouds
# (exp_COMMAND-scan-gap.sh), and on the training families' own scan validation split.
# Validation sets only; never scored on a test set. Per-epoch log: train_log-exp-scan-centroid.csv.
# The trainer keeps freed memory for reuse (training/malloc_tuning.h, 1.4x faster epochs on the
# centroid clouds than when exp_COMMAND-families-256.sh ran, so this run has more epochs in its hour).
set -e
cd /work/main
B=build/inference
F=/work/out/fam
O=/work/out/scan
t0=$SECONDS
[ -f $O/data-train-1-scan/train.esseg ] ||
  $B/echosight-seg-dataset --from-scans $O/scans-train-1 --out $O/data-train-1-scan
# The training families' scan validation split as a test.esseg that echosight-eval-seg reads.
mkdir -p $O/val-train-1-scan
ln -sf ../data-train-1-scan/val.esseg $O/val-train-1-scan/test.esseg
$B/echosight-train-seg --data $F/data-train --data $O/data-train-1-scan --out $O/seg-scan-centroid \
  --preset cpu --skip 2 --variants partial --epochs 400 --batch 16 --lr 2e-3 --lr-halve-every 40 \
  --train-points 256 --seed 1 --threads 2 --time-limit-min 60 --recalibrate-bn --adjust-logits \
  > $O/train-scan-centroid.log 2>&1
echo "trained and recalibrated in $((SECONDS - t0)) s"
for w in $O/seg-scan-centroid/recalibrated.esw $F/seg-fam256/recalibrated.esw; do
  n=$(basename $(dirname $w))-$(basename $w .esw)
  for d in $F/val-heldout-8 $O/val-heldout-8-scan $O/val-train-1-scan; do
    e=$O/eval-$n-$(basename $d)
    [ -f $e/metrics.json ] || $B/echosight-eval-seg --weights $w --data $d --out $e > $e.log 2>&1
    echo "$n on $(basename $d): $(tail -1 $e.log)"
  done
done
echo "all in $((SECONDS - t0)) s"
