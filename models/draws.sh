#!/bin/bash
# Six evaluation draws of MODEL with the given `pvtrack eval` options: the model as it is (draw
# 0) and with five weight perturbations (`--perturb 1e-5 --perturb-seed 1..5`), on KITTI-resim
# scene 17 and the 21 robot scenes (7 scenarios x seeds 1-3, 100 VLP-16 scans). One line per
# draw, in the order they finish: "DRAW KITTI-resim open-field slope grove corridor
# crowd-crossing night stairs", each scenario the mean of its seeds. What
# models/mean-of-six.sh and models/int8.sh summarise.
# Usage: models/draws.sh WORKDIR MODEL [EVAL OPTIONS...]   (WORKDIR/kitti-val as made by
# models/train.sh; the robot scenes are simulated into WORKDIR/val/ and val2/ if missing).
# SEEDS="4 5 6" takes other robot seeds (default "1 2 3", the validation scenes the loop was
# tuned on; models/test-split.sh uses 4-6, which nothing was tuned on). FIELD=off_target_frames
# (or any number in the `--json` report) reports that instead of `success`.
set -euo pipefail
WORK=${1:?usage: models/draws.sh WORKDIR MODEL [EVAL OPTIONS...]}
MODEL=${2:?usage: models/draws.sh WORKDIR MODEL [EVAL OPTIONS...]}
shift 2
REPO=$(cd "$(dirname "$0")/.." && pwd)
export P=$REPO/target/release/pvtrack WORK MODEL OPTIONS="$*" SEEDS=${SEEDS:-1 2 3} FIELD=${FIELD:-success}
# Seed 1's folder is WORKDIR/val/robot-S (models/evaluate.sh's), any other's val2/robot-S-N.
scene() { if [ "$2" = 1 ]; then echo "$WORK/val/robot-$1"; else echo "$WORK/val2/robot-$1-$2"; fi; }
export -f scene
for sc in open-field slope grove corridor crowd-crossing night stairs; do
  for seed in $SEEDS; do
    d=$(scene $sc $seed)
    [ -d "$d" ] || $P sim robot --scenario $sc --seed $seed --frames 100 --out "$d" >/dev/null
  done
done
one() { # draw (0: the model as it is)
  local extra=() line s sum
  [ "$1" != 0 ] && extra=(--perturb 1e-5 --perturb-seed "$1")
  # shellcheck disable=SC2086 # OPTIONS are words
  line="$1 $($P eval --data "$WORK/kitti-val" --scenes 17 --tracker pvtrack --model "$MODEL" "${extra[@]}" $OPTIONS --json | jq ".$FIELD")"
  for sc in open-field slope grove corridor crowd-crossing night stairs; do
    sum=0 n=0
    for seed in $SEEDS; do
      # shellcheck disable=SC2086
      s=$($P eval --data "$(scene $sc $seed)" --scenes 0 --tracker pvtrack --model "$MODEL" "${extra[@]}" $OPTIONS --json | jq ".$FIELD")
      sum=$(echo "$sum + $s" | bc -l) n=$((n + 1))
    done
    line="$line $(echo "$sum / $n" | bc -l)"
  done
  echo "$line"
}
export -f one
seq 0 5 | xargs -P2 -I{} bash -c 'one {}'
