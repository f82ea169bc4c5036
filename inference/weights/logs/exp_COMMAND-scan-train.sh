#!/bin/bash
# Issue #26 item 2 (2026-12-25, started on the 2-core dev VM): the scan clouds of the training
# dataset of exp_COMMAND-families.sh (train_families, seed 1, 1000 objects; --export-meshes leaves
# its three split files byte-identical), every object scanned (quick preset, about 3.2 s a scan
# two at a time, so about 55 minutes for the 1000), for training on what the worker sees. The
# scan is resumable: run it again to finish a stopped one (this one was resumed twice; 1000 of
# 1000 done at 12:04, 1749 s for the last 593;
# --from-scans: train 600, val 100, test 300 clouds, none skipped, 79 s). Trained on: exp_COMMAND-scan-centroid-train.sh.
set -e
cd /work/main
B=build/inference
O=/work/out/scan
$B/echosight-seg-dataset --airplanes train_families --seed 1 --count 1000 \
  --out $O/train-1-centroids --export-meshes $O/meshes-train-1
for f in train val test; do cmp $O/train-1-centroids/$f.esseg /work/out/fam/data-train/$f.esseg; done
scripts/scan-dataset $O/meshes-train-1 $O/scans-train-1 --jobs 2
$B/echosight-seg-dataset --from-scans $O/scans-train-1 --out $O/data-train-1-scan
