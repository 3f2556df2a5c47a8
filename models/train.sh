#!/bin/bash
# Makes the training data with the simulator and trains the shipped model (models/pvtrack.pvw).
# Usage: models/train.sh WORKDIR   (about 12 GB of simulated data go into WORKDIR)
# The log of the run that made the shipped model is models/train.log; the range offset it needs
# (PvTrackerConfig::range_offset) is measured on the robot folders last, models/calibrate.log.
set -euo pipefail
WORK=${1:?usage: models/train.sh WORKDIR}
REPO=$(cd "$(dirname "$0")/.." && pwd)
LABELS=${PVTRACK_DATA:-$REPO/../shared/data}/kitti/tracking/training
cargo build --release -p pvtrack-std --manifest-path "$REPO/Cargo.toml"
P=$REPO/target/release/pvtrack
mkdir -p "$WORK"
cd "$WORK"
# KITTI-resim training scenes, each over the frame range its pedestrians span (scenes 3, 5, 6
# and 8 have none). Scenes 11, 13, 15, 16 and 17 are the validation suite's (models/suite.sh):
# nothing here trains on them or picks the exported epoch by them; scene 14 picks the epoch.
for sr in 0:0-153 1:130-376 2:53-232 4:190-305 7:152-667 9:143-171 10:159-218 12:13-76 14:0-60; do
  s=${sr%%:*}; r=${sr##*:}
  [ -d kitti-$s ] || $P sim kitti --labels "$LABELS" --scenes $s --frames $r --out kitti-$s
done
# Robot scenes, every scenario, 16 and 64 beams, 150 scans each (seed 100; evaluation uses seed 1).
ROBOT=()
for sc in open-field slope grove corridor crowd-crossing night stairs; do
  for li in vlp16 qt64; do
    [ -d robot-$sc-$li ] || $P sim robot --scenario $sc --lidar $li --seed 100 --frames 150 --out robot-$sc-$li
    ROBOT+=(--data robot-$sc-$li)
  done
done
KITTI=()
for s in 0 1 2 4 7 9 10 12; do KITTI+=(--data kitti-$s); done
$P train "${KITTI[@]}" "${ROBOT[@]}" --val kitti-14 --val-scenes 14 \
  --epochs 12 --decay-every 5 --lr 5e-4 --batch 32 --seed 1 \
  --out "$REPO/models/pvtrack.pvw" --checkpoint "$WORK/pvtrack.ckpt" "${@:2}"
# The model's centre sits short of the person along the line from the LiDAR: measure the
# offset on the robot folders (they carry odometry; the KITTI-resim scenes' driving car lags).
$P calibrate "${ROBOT[@]}" --model "$REPO/models/pvtrack.pvw"
