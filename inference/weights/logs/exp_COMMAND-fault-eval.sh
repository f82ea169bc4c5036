#!/bin/bash
# Issue #26 item 2 (2026-12-25): every candidate scored on the validation sets, clean and with
# the scanner's faults put in (echosight-eval-seg --gap-prob / --outliers, fault seed 1: the same
# faulty clouds for every model; docs/segmentation.md "Scoring on faulty clouds"). Validation
# sets only. Prints one line per (model, set, faults); the metrics.json files stay in
# /work/out/scan/fault-eval/.
# Which model ships (rule written down before the augmented run was scored): the highest mean,
# over the five clean validation sets, of min(class mean, overall) - the two targets,
# on centroid and scan clouds, held-out and training families, airplanes and ships. The faulty
# clouds measure the augmentation; they do not pick the model.
cd /work/main
B=build/inference
F=/work/out/fam
O=/work/out/scan
E=$O/fault-eval
mkdir -p $E
declare -A W=(
  [shipped]=inference/weights/pointnet_seg_cpu.esw
  [centroid-slow]=$F/seg-fam256/recalibrated.esw
  [centroid]=$O/seg-centroid-fast/recalibrated.esw
  [centroid+scan]=$O/seg-scan-centroid/recalibrated.esw
  [centroid+scan+aug]=$O/seg-scan-centroid-aug/recalibrated.esw
)
declare -A D=(
  [heldout-centroid]=$F/val-heldout-8
  [heldout-scan]=$O/val-heldout-8-scan
  [train-families-scan]=$O/val-train-1-scan
  [classic-centroid]=/work/out/seg-exp/val-classic-8
  [heldout-ships]=/work/out/ships/val-ships-held_out_families-8
)
declare -A X=([clean]="" [gap0.3]="--gap-prob 1 --gap-width 0.3" [echoes0.05]="--outliers 0.05")
for m in shipped centroid-slow centroid centroid+scan centroid+scan+aug; do
  [ -f "${W[$m]}" ] || { echo "$m: ${W[$m]} missing, skipped"; continue; }
  for d in heldout-centroid heldout-scan train-families-scan classic-centroid heldout-ships; do
    for x in clean gap0.3 echoes0.05; do
      case $d in classic-centroid | heldout-ships) [ $x = clean ] || continue ;; esac
      e=$E/$m--$d--$x
      [ -f $e/metrics.json ] || $B/echosight-eval-seg --weights ${W[$m]} --data ${D[$d]} --out $e \
        ${X[$x]} > $e.log 2>&1
      echo "$m | $d | $x | $(tail -1 $e.log)"
    done
  done
done
