#!/bin/bash
# One row of the README's "mean of six runs" figures: MODEL with the given `pvtrack eval` options,
# run as it is and with five weight perturbations (`--perturb 1e-5 --perturb-seed 1..5`), on
# KITTI-resim scene 17 and the 21 robot scenes (7 scenarios x seeds 1-3, 100 VLP-16 scans).
# Usage: models/mean-of-six.sh WORKDIR MODEL [EVAL OPTIONS...]   (WORKDIR/kitti-val as made by
# models/train.sh; the robot scenes are simulated into WORKDIR/val/ and val2/ if missing). Prints "KITTI-resim mean (range) | the seven
# scenario means | robot mean"; about 80 s on two cores.
set -euo pipefail
WORK=${1:?usage: models/mean-of-six.sh WORKDIR MODEL [EVAL OPTIONS...]}
MODEL=${2:?usage: models/mean-of-six.sh WORKDIR MODEL [EVAL OPTIONS...]}
shift 2
REPO=$(cd "$(dirname "$0")/.." && pwd)
export P=$REPO/target/release/pvtrack WORK MODEL OPTIONS="$*"
for sc in open-field slope grove corridor crowd-crossing night stairs; do
  [ -d "$WORK/val/robot-$sc" ] || $P sim robot --scenario $sc --seed 1 --frames 100 --out "$WORK/val/robot-$sc" >/dev/null
  for seed in 2 3; do
    d=$WORK/val2/robot-$sc-$seed
    [ -d "$d" ] || $P sim robot --scenario $sc --seed $seed --frames 100 --out "$d" >/dev/null
  done
done
one() { # draw (0: the model as it is): "draw KITTI-resim scenario-1 ... scenario-7"
  local extra=() line s sum
  [ "$1" != 0 ] && extra=(--perturb 1e-5 --perturb-seed "$1")
  # shellcheck disable=SC2086 # OPTIONS are words
  line="$1 $($P eval --data "$WORK/kitti-val" --scenes 17 --tracker pvtrack --model "$MODEL" "${extra[@]}" $OPTIONS --json | jq .success)"
  for sc in open-field slope grove corridor crowd-crossing night stairs; do
    sum=0
    for d in "$WORK/val/robot-$sc" "$WORK/val2/robot-$sc-2" "$WORK/val2/robot-$sc-3"; do
      # shellcheck disable=SC2086
      s=$($P eval --data "$d" --scenes 0 --tracker pvtrack --model "$MODEL" "${extra[@]}" $OPTIONS --json | jq .success)
      sum=$(echo "$sum + $s" | bc -l)
    done
    line="$line $(echo "$sum / 3" | bc -l)"
  done
  echo "$line"
}
export -f one
seq 0 5 | xargs -P2 -I{} bash -c 'one {}' | awk '
  { k += $2; if (NR == 1 || $2 < kmin) kmin = $2; if (NR == 1 || $2 > kmax) kmax = $2
    for (i = 3; i <= 9; i++) { s[i] += $i; r += $i / 7 } }
  END { printf "%.1f (%.1f–%.1f) |", k / NR, kmin, kmax
        for (i = 3; i <= 9; i++) printf " %.1f", s[i] / NR
        printf " | %.1f\n", r / NR }'
