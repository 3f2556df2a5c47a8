#!/bin/bash
# The README's Results tables: every number comes from `pvtrack eval --json` runs made here.
# Usage: models/evaluate.sh WORKDIR [MODEL]   (WORKDIR as for models/train.sh; MODEL defaults to
# the shipped models/pvtrack.pvw). Robot validation scenes (seed 1, 100 scans, VLP-16) are
# simulated into WORKDIR/val/ if missing. JSON reports go to WORKDIR/results/.
set -euo pipefail
WORK=${1:?usage: models/evaluate.sh WORKDIR [MODEL]}
REPO=$(cd "$(dirname "$0")/.." && pwd)
MODEL=${2:-$REPO/models/pvtrack.pvw}
P=$REPO/target/release/pvtrack
SCENARIOS="open-field slope grove corridor crowd-crossing night stairs"
mkdir -p "$WORK/val" "$WORK/results"
for sc in $SCENARIOS; do
  [ -d "$WORK/val/robot-$sc" ] || $P sim robot --scenario $sc --seed 1 --frames 100 --out "$WORK/val/robot-$sc"
done
run() { # name data scenes tracker [ablate]
  local out=$WORK/results/$1.json
  if [ "$4" = baseline ]; then
    $P eval --data "$2" --scenes "$3" --tracker baseline --json > "$out"
  else
    $P eval --data "$2" --scenes "$3" --tracker pvtrack --model "$MODEL" ${5:+--ablate $5} --json > "$out"
  fi
  jq -r --arg n "$1" '"\($n)\t\(.success*10|round/10)\t\(.precision*10|round/10)\t\(.lost_frames)\t\(.off_target_frames)\t\(.frames)\t\(.fps|round)"' "$out"
}
echo -e "run\tsuccess\tprecision\tlost\toff\tframes\tfps"
run kitti-pvtrack "$WORK/kitti-val" 17 pvtrack
run kitti-points-only "$WORK/kitti-val" 17 pvtrack no-image
run kitti-baseline "$WORK/kitti-val" 17 baseline
for sc in $SCENARIOS; do
  d=$WORK/val/robot-$sc
  run robot-$sc-pvtrack "$d" 0 pvtrack
  for a in no-image no-points no-spvt no-priors no-anti-shake; do run robot-$sc-$a "$d" 0 pvtrack $a; done
  run robot-$sc-baseline "$d" 0 baseline
done
