#!/usr/bin/env bash
# scripts/check-layers on a small tree of its own: an include that goes up the table, one that
# skips to a layer not used, one not rooted at the repository and a file in no layer are each
# named with file and line; the same tree without them passes.
set -euo pipefail
check=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
mkdir -p "$t/cmake" "$t/pipeline/low" "$t/pipeline/mid" "$t/pipeline/high" "$t/docs"
cat > "$t/cmake/layers.txt" <<'T'
low      pipeline/low/*     -
mid      pipeline/mid/*     low
high     pipeline/high/*    mid
T
echo '#pragma once' > "$t/pipeline/low/a.h"
printf '#pragma once\n#include "pipeline/low/a.h"\n' > "$t/pipeline/mid/b.h"
printf '#include "pipeline/mid/b.h"\n#include "pipeline/low/a.h"\n' > "$t/pipeline/high/c.cpp"
out=$(python3 "$check" --root "$t" 2>&1) || { echo "clean tree refused: $out"; exit 1; }
echo "$out" | grep -q "3 includes follow" || { echo "unexpected: $out"; exit 1; }

printf '#pragma once\n#include "pipeline/mid/b.h"\n' > "$t/pipeline/low/up.h"   # upwards
printf '#include "b.h"\n' > "$t/pipeline/mid/bare.cpp"                          # not rooted
mkdir -p "$t/pipeline/other" && echo '' > "$t/pipeline/other/x.h"               # no layer
if out=$(python3 "$check" --root "$t" 2>&1); then echo "violations passed: $out"; exit 1; fi
for want in 'pipeline/low/up.h:2: #include "pipeline/mid/b.h": layer low may not use layer mid' \
            'pipeline/mid/bare.cpp:1: #include "b.h" is not a path from the repository' \
            'pipeline/other/x.h: in no layer' 'check-layers: 3 violation(s)'; do
  echo "$out" | grep -qF "$want" || { echo "missing '$want' in: $out"; exit 1; }
done

# A table whose layer uses one listed below it is refused.
printf 'low pipeline/low/* mid\nmid pipeline/mid/* low\n' > "$t/cmake/layers.txt"
if out=$(python3 "$check" --root "$t" 2>&1); then echo "cyclic table passed"; exit 1; fi
echo "$out" | grep -qF 'low uses mid, which is listed below it' || { echo "$out"; exit 1; }
echo "check-layers: every violation named"
