#!/bin/bash
# Issue #26 (2026-12-25, 2-core dev VM, beside a training run): the shipped segmentation weights
# on validation sets of the ship layout mixes (seed 8, 200 objects: 100 classic airplanes, 100
# ships of the mix; the 180 partial clouds of each set's test split, the worker's 4 rotations).
# Validation only: these seed-8 sets choose settings, no test set is scored here.
set -e
cd /work/main
B=build/inference
O=/work/out/ships
mkdir -p $O
for m in seen unseen held_out_families; do
  $B/echosight-seg-dataset --ships $m --seed 8 --count 200 --out $O/val-ships-$m-8
  $B/echosight-eval-seg --weights inference/weights/pointnet_seg_cpu.esw --data $O/val-ships-$m-8 \
    --out $O/eval-shipped-val-ships-$m-8
done
