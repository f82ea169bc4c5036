#!/bin/bash
# Issue #26 item 3 (2026-12-25, 2-core dev VM, niced beside a training run): the frozen second
# test set (held-out families, seed 7; echosight-seg-dataset --export-meshes leaves its files
# byte-identical, checked by cmp) as scan clouds as well: its 90 test-split objects scanned
# through the simulator (quick preset), as exp_COMMAND-scan-gap.sh made the validation scans.
# Scored once, with the shipped model only (inference/weights/README.md).
set -e
cd /work/main
B=build/inference
T=/work/out/test7
[ -f $T/heldout-7-centroids/test.esseg ] ||
  $B/echosight-seg-dataset --airplanes held_out_families --seed 7 --count 300 \
    --out $T/heldout-7-centroids --export-meshes $T/meshes-heldout-7
cmp $T/heldout-7-centroids/test.esseg /work/out/fam/test-heldout-7/test.esseg
scripts/scan-dataset $T/meshes-heldout-7 $T/scans-heldout-7 --split test --jobs 2 --build /tmp/scanbuild
$B/echosight-seg-dataset --from-scans $T/scans-heldout-7 --out $T/test-heldout-7-scan
