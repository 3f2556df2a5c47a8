#!/bin/bash
# The README's held-out figures: robot seeds 4-6 of every scenario (21 scenes, 100 VLP-16 scans
# each), which no setting of the tracking loop was tuned on (the validation seeds 1-3 were).
# PVTrack and points only as means of six draws (models/mean-of-six.sh with SEEDS="4 5 6"), the
# classical baseline one run per scene (it has no weights). Columns as models/mean-of-six.sh's;
# the KITTI-resim column is scene 17 as always (KITTI has no held-out pedestrian scene here).
# Usage: models/test-split.sh WORKDIR   (as for models/mean-of-six.sh). About 5 minutes.
# SEEDS="7 8 9" runs another split: 4-6 were looked at once c46de87's fault was found on seed 6,
# 7-9 were first run on that change (before and after it) and nothing was tuned on them.
set -euo pipefail
WORK=${1:?usage: models/test-split.sh WORKDIR}
HERE=$(cd "$(dirname "$0")" && pwd)
REPO=$(cd "$HERE/.." && pwd)
P=$REPO/target/release/pvtrack
SHIPPED=$HERE/pvtrack.pvw
export SEEDS=${SEEDS:-4 5 6}
echo "row | KITTI-resim 17 (range) | open-field slope grove corridor crowd-crossing night stairs | robot mean"
echo "PVTrack | $("$HERE/mean-of-six.sh" "$WORK" "$SHIPPED")"
echo "points only | $("$HERE/mean-of-six.sh" "$WORK" "$SHIPPED" --ablate no-image)"
line="baseline | $(printf '%.1f' "$($P eval --data "$WORK/kitti-val" --scenes 17 --tracker baseline --json | jq .success)") |"
total=0
for sc in open-field slope grove corridor crowd-crossing night stairs; do
  sum=0 n=0
  for seed in $SEEDS; do
    s=$($P eval --data "$WORK/val2/robot-$sc-$seed" --scenes 0 --tracker baseline --json | jq .success)
    sum=$(echo "$sum + $s" | bc -l) n=$((n + 1))
  done
  mean=$(echo "$sum / $n" | bc -l)
  total=$(echo "$total + $mean / 7" | bc -l)
  line="$line $(printf '%.1f' "$mean")"
done
echo "$line | $(printf '%.1f' "$total")"
