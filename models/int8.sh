#!/bin/bash
# The README's int8 table: the shipped model and three int8 versions of it, each evaluated as it
# is and with five weight perturbations (`pvtrack eval --perturb 1e-5 --perturb-seed 1..5`), on
# KITTI-resim scene 17 and 21 robot scenes (7 scenarios × seeds 1–3, 100 VLP-16 scans each).
# Usage: models/int8.sh WORKDIR   (WORKDIR/kitti-val as made by models/train.sh; the robot
# scenes are simulated into WORKDIR/val/ and WORKDIR/val2/ if missing). About 9 minutes.
set -euo pipefail
WORK=${1:?usage: models/int8.sh WORKDIR}
REPO=$(cd "$(dirname "$0")/.." && pwd)
P=$REPO/target/release/pvtrack
SCENARIOS="open-field slope grove corridor crowd-crossing night stairs"
mkdir -p "$WORK/val" "$WORK/val2" "$WORK/int8"
for sc in $SCENARIOS; do
  [ -d "$WORK/val/robot-$sc" ] || $P sim robot --scenario $sc --seed 1 --frames 100 --out "$WORK/val/robot-$sc"
  for seed in 2 3; do
    d=$WORK/val2/robot-$sc-$seed
    [ -d "$d" ] || $P sim robot --scenario $sc --seed $seed --frames 100 --out "$d"
  done
done
F32=$REPO/models/pvtrack.pvw
$P quantize --model "$F32" --out "$WORK/int8/default.pvw" >/dev/null
$P quantize --model "$F32" --out "$WORK/int8/keep-proposal.pvw" --keep-f32 hpn.proposal. >/dev/null
$P quantize --model "$F32" --out "$WORK/int8/all.pvw" --all-int8 >/dev/null
run() { # model [perturb seed]: "KITTI-resim Success  robot mean Success"
  local extra=() sum=0 s
  [ -n "${2:-}" ] && extra=(--perturb 1e-5 --perturb-seed "$2")
  local k
  k=$($P eval --data "$WORK/kitti-val" --scenes 17 --tracker pvtrack --model "$1" "${extra[@]}" --json | jq .success)
  for sc in $SCENARIOS; do
    for d in "$WORK/val/robot-$sc" "$WORK/val2/robot-$sc-2" "$WORK/val2/robot-$sc-3"; do
      s=$($P eval --data "$d" --scenes 0 --tracker pvtrack --model "$1" "${extra[@]}" --json | jq .success)
      sum=$(echo "$sum + $s" | bc -l)
    done
  done
  echo "$k $(echo "$sum / 21" | bc -l)"
}
# Every run on stderr ("model draw: KITTI-resim robot-mean"), the summary on stdout.
echo -e "model\tbytes\tKITTI-resim 17\trobot mean\tKITTI mean of 6 (range)\trobot mean of 6 (range)"
for m in "$F32" "$WORK/int8/default.pvw" "$WORK/int8/keep-proposal.pvw" "$WORK/int8/all.pvw"; do
  first=$(run "$m")
  echo "$(basename "$m") as it is: $first" >&2
  all=$first
  for seed in 1 2 3 4 5; do
    one=$(run "$m" $seed)
    echo "$(basename "$m") --perturb-seed $seed: $one" >&2
    all="$all"$'\n'"$one"
  done
  echo "$all" | awk -v n="$(basename "$m")" -v b="$(stat -c %s "$m")" -v f="$first" '
    NR == 1 { kmin = kmax = $1; rmin = rmax = $2 }
    { k += $1; r += $2; if ($1 < kmin) kmin = $1; if ($1 > kmax) kmax = $1;
      if ($2 < rmin) rmin = $2; if ($2 > rmax) rmax = $2 }
    END { split(f, x, " ");
      printf "%s\t%d\t%.1f\t%.1f\t%.1f (%.1f–%.1f)\t%.1f (%.1f–%.1f)\n", n, b, x[1], x[2],
        k / NR, kmin, kmax, r / NR, rmin, rmax }'
done
