#!/bin/bash
# Issue #26 item 2 (2026-12-25, 2-core dev VM, beside a training run): the domain gap between
# centroid clouds and scan clouds of the same objects. The held-out families' validation set
# (seed 8, as exp_COMMAND-families.sh made it; --export-meshes leaves its files byte-identical),
# its 60 test-split objects scanned through the simulator (quick preset), both scored with the
# shipped weights and the 256-point train_families run (exp_COMMAND-families-256.sh).
# Validation sets only. Figures: docs/segmentation.md, "Training clouds from the scan path".
set -e
cd /work/main
B=build/inference
O=/work/out/scan
$B/echosight-seg-dataset --airplanes held_out_families --seed 8 --count 200 \
  --out $O/heldout-8-centroids --export-meshes $O/meshes-heldout-8
cmp $O/heldout-8-centroids/test.esseg /work/out/fam/val-heldout-8/test.esseg
scripts/scan-dataset $O/meshes-heldout-8 $O/scans-heldout-8 --split test --jobs 2   # 213 s
$B/echosight-seg-dataset --from-scans $O/scans-heldout-8 --out $O/val-heldout-8-scan
for w in inference/weights/pointnet_seg_cpu.esw /work/out/fam/seg-fam256/recalibrated.esw; do
  n=$(basename $(dirname $w))-$(basename $w .esw)
  $B/echosight-eval-seg --weights $w --data $O/val-heldout-8-scan --out $O/eval-$n-scan
done
