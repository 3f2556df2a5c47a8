#!/bin/bash
# The README's table of the tracking loop's stages: each row one `models/mean-of-six.sh` run of
# the shipped model, and of the README's seed-2 model when WORKDIR/pvtrack-s2.pvw exists (the
# recipe of models/train.sh with --seed 2).
# Usage: models/stages.sh WORKDIR   (as for models/mean-of-six.sh). About 18 min.
set -euo pipefail
WORK=${1:?usage: models/stages.sh WORKDIR}
HERE=$(cd "$(dirname "$0")" && pwd)
SHIPPED=$HERE/pvtrack.pvw
row() { echo "$1 | $("$HERE/mean-of-six.sh" "$WORK" "${@:2}")"; }
echo "row | KITTI-resim 17 (range) | open-field slope grove corridor crowd-crossing night stairs | robot mean"
row "PVTrack" "$SHIPPED"
row "points only" "$SHIPPED" --ablate no-image
row "no footprint exemption" "$SHIPPED" --footprint-exempt-radius 0
row "no centre smoothing" "$SHIPPED" --centre-gain 1
row "no contrast gate" "$SHIPPED" --min-image-contrast 0
row "no blending" "$SHIPPED" --blend-radius 0
row "blend radius 0.4 m (the default before 463de01)" "$SHIPPED" --blend-radius 0.4
row "no range offset" "$SHIPPED" --range-offset 0
row "no occlusion handling (hold and lean)" "$SHIPPED" --occlusion-radius 0
row "the settings of 017a80d (blend 0.4 m, range offset 0.027 m, no occlusion handling)" "$SHIPPED" --blend-radius 0.4 --range-offset 0.027 --occlusion-radius 0
row "none of the five (the settings of 0b37832: blend 0.4 m, nothing else)" "$SHIPPED" --blend-radius 0.4 --footprint-exempt-radius 0 --centre-gain 1 --min-image-contrast 0 --range-offset 0 --occlusion-radius 0
if [ -f "$WORK/pvtrack-s2.pvw" ]; then
  row "seed 2, PVTrack" "$WORK/pvtrack-s2.pvw"
  row "seed 2, points only" "$WORK/pvtrack-s2.pvw" --ablate no-image
fi
