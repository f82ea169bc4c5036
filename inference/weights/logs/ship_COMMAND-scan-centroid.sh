#!/bin/bash
# Issue #26 item 3 (2026-12-25): ships the segmentation model the rule of exp_COMMAND-fault-eval.sh
# picked on validation data (argument: its recalibrated.esw), then scores it once on its own
# test splits (the train_families centroid dataset's and its scans') and on the frozen second
# test set (held-out families, seed 7: centroid clouds and scans, exp_COMMAND-test7-scans.sh),
# with the worker's test-time setting (4 rotations, echosight-eval-seg's default).
# The metrics go to inference/weights/eval/metrics-shipped-*.json.
set -e
cd /work/main
M=${1:?usage: ship_COMMAND-scan-centroid.sh WEIGHTS.esw}
B=build/inference
O=/work/out/ship
mkdir -p $O
cp "$M" inference/weights/pointnet_seg_cpu.esw
declare -A T=(
  [own-centroid]=/work/out/fam/data-train
  [own-scan]=/work/out/scan/data-train-1-scan
  [heldout7-centroid]=/work/out/fam/test-heldout-7
  [heldout7-scan]=/work/out/test7/test-heldout-7-scan
)
for t in own-centroid own-scan heldout7-centroid heldout7-scan; do
  $B/echosight-eval-seg --weights inference/weights/pointnet_seg_cpu.esw --data ${T[$t]} \
    --out $O/$t > $O/$t.log 2>&1
  cp $O/$t/metrics.json inference/weights/eval/metrics-shipped-$t.json
  echo "$t: $(tail -1 $O/$t.log)"
done
cp $O/own-centroid/clouds.png inference/weights/eval/clouds-shipped-own-centroid.png
