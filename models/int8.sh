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
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$WORK/int8"
F32=$REPO/models/pvtrack.pvw
$P quantize --model "$F32" --out "$WORK/int8/default.pvw" >/dev/null
$P quantize --model "$F32" --out "$WORK/int8/keep-proposal.pvw" --keep-f32 hpn.proposal. >/dev/null
$P quantize --model "$F32" --out "$WORK/int8/all.pvw" --all-int8 >/dev/null
# Every draw on stderr (models/draws.sh's lines), the summary on stdout: the model as it is
# (draw 0) and the six draws' means and ranges, KITTI-resim and the robot mean.
echo -e "model\tbytes\tKITTI-resim 17\trobot mean\tKITTI mean of 6 (range)\trobot mean of 6 (range)"
for m in "$F32" "$WORK/int8/default.pvw" "$WORK/int8/keep-proposal.pvw" "$WORK/int8/all.pvw"; do
  "$HERE/draws.sh" "$WORK" "$m" | tee /dev/stderr | awk -v n="$(basename "$m")" -v b="$(stat -c %s "$m")" '
    { robot = 0; for (i = 3; i <= 9; i++) robot += $i / 7
      if (NR == 1 || $2 < kmin) kmin = $2; if (NR == 1 || $2 > kmax) kmax = $2
      if (NR == 1 || robot < rmin) rmin = robot; if (NR == 1 || robot > rmax) rmax = robot
      k += $2; r += robot
      if ($1 == 0) { k0 = $2; r0 = robot } }
    END { printf "%s\t%d\t%.1f\t%.1f\t%.1f (%.1f–%.1f)\t%.1f (%.1f–%.1f)\n", n, b, k0, r0,
        k / NR, kmin, kmax, r / NR, rmin, rmax }'
done
