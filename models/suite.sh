#!/bin/bash
# The validation suite: one table over every validation set at once. Every change to the model,
# the training or the tracking loop is judged here (DESIGN.md, "Tracking protocol").
#
# Sets (none of them trained the model or chose a setting of the loop before it was in the suite):
# - KITTI-resim held out: KITTI tracking scenes 11, 13, 15, 16 and 17 re-sensed by the simulator
#   (86 pedestrian tracklets, 4,691 frames; a parked car, a car in a crowd, three driving cars);
#   the shipped recipe (models/train.sh) trains on the other KITTI scenes only.
# - Robot: seeds 11-13 of every `pvtrack sim robot` scenario (21 scenes, 100 VLP-16 scans).
# - PandaSet: the real Pandar64 + camera scenes 1-2 of ../shared/data/pandaset (19 tracklets).
#
# PVTrack and points only are means of DRAWS draws (the model as it is and with weight
# perturbations `--perturb 1e-5 --perturb-seed 1..`), the baseline one run (it has no weights).
# The suite mean is the mean of the three sets' Success. A change is kept only when the suite
# mean rises and PandaSet's figure does not fall.
#
# Usage: models/suite.sh WORKDIR [MODEL] [EVAL OPTIONS...]
#   WORKDIR holds the simulated sets (made here when missing: about 4 GB and 3 minutes);
#   MODEL defaults to models/pvtrack.pvw; EVAL OPTIONS go to every PVTrack run.
#   DRAWS=3 (default) sets the draws; JOBS=2 the runs in parallel; PVTRACK=BINARY another build
#   of pvtrack (default target/release/pvtrack); LABEL=NAME the results folder's name. The JSON reports land in
#   WORKDIR/suite-results/<label>/ and the table is printed and written there as table.txt.
set -euo pipefail
WORK=${1:?usage: models/suite.sh WORKDIR [MODEL] [EVAL OPTIONS...]}
REPO=$(cd "$(dirname "$0")/.." && pwd)
MODEL=${2:-$REPO/models/pvtrack.pvw}
shift $(($# >= 2 ? 2 : 1))
OPTIONS="$*"
DATA=${PVTRACK_DATA:-$REPO/../shared/data}
P=${PVTRACK:-$REPO/target/release/pvtrack}
DRAWS=${DRAWS:-3}
JOBS=${JOBS:-2}
KITTI_SCENES=11,13,15,16,17
ROBOT_SEEDS="11 12 13"
SCENARIOS="open-field slope grove corridor crowd-crossing night stairs"
LABEL=${LABEL:-$(basename "$MODEL" .pvw)${OPTIONS:+-$(echo "$OPTIONS" | tr -c 'a-zA-Z0-9.\n-' _)}}
OUT=$WORK/suite-results/$LABEL
[ -x "$P" ] || cargo build --release --quiet -p pvtrack-std --manifest-path "$REPO/Cargo.toml"
mkdir -p "$WORK/suite-robot" "$OUT"

[ -d "$WORK/suite-kitti" ] ||
  $P sim kitti --labels "$DATA/kitti/tracking/training" --scenes $KITTI_SCENES --out "$WORK/suite-kitti" >/dev/null
for sc in $SCENARIOS; do
  for seed in $ROBOT_SEEDS; do
    d=$WORK/suite-robot/$sc-$seed
    [ -d "$d" ] || $P sim robot --scenario $sc --seed $seed --frames 100 --out "$d" >/dev/null
  done
done

# One job per line: "NAME DATA SCENES TRACKER DRAW [ABLATE]".
jobs() {
  local sets=("kitti $WORK/suite-kitti $KITTI_SCENES" "pandaset $DATA/pandaset 1-2")
  for sc in $SCENARIOS; do
    for seed in $ROBOT_SEEDS; do sets+=("robot-$sc-$seed $WORK/suite-robot/$sc-$seed 0"); done
  done
  for s in "${sets[@]}"; do
    echo "$s baseline 0"
    for draw in $(seq 0 $((DRAWS - 1))); do
      echo "$s pvtrack $draw"
      echo "$s pvtrack $draw no-image"
    done
  done
}
one() {
  set -euo pipefail
  read -r name data scenes tracker draw ablate <<<"$1"
  local file=$OUT/$name.$tracker${ablate:+-$ablate}.$draw.json extra=()
  [ -s "$file" ] && return
  if [ "$tracker" = pvtrack ]; then
    extra=(--model "$MODEL")
    [ "$draw" != 0 ] && extra+=(--perturb 1e-5 --perturb-seed "$draw")
    [ -n "$ablate" ] && extra+=(--ablate "$ablate")
    # shellcheck disable=SC2206 # OPTIONS are words
    extra+=($OPTIONS)
  fi
  $P eval --data "$data" --scenes "$scenes" --tracker "$tracker" "${extra[@]}" --json >"$file.tmp"
  mv "$file.tmp" "$file"
}
export -f one
export OUT MODEL OPTIONS P
jobs | xargs -P "$JOBS" -I{} bash -c 'one "{}"'

# The table: per set, each row's mean over its draws (robot: over its 21 scenes too).
mean() { # FIELD GLOB...: the mean of FIELD over the files
  local field=$1
  shift
  jq -s "map($field) | add / length" "$@"
}
row() { # SET PATTERN: "success precision" of the files SET.PATTERN.*.json (robot: robot-*)
  local glob=("$OUT"/$1.$2.*.json)
  printf '%.1f / %.1f' "$(mean .success "${glob[@]}")" "$(mean .precision "${glob[@]}")"
}
range() { # the lowest and highest Success of PVTrack's draws (robot: of their scene means)
  local set=$1 lo hi
  if [ "$set" = "robot-*" ]; then
    read -r lo hi < <(for d in $(seq 0 $((DRAWS - 1))); do mean .success "$OUT"/robot-*.pvtrack.$d.json; done |
      sort -g | sed -n '1p;$p' | tr '\n' ' ')
  else
    read -r lo hi < <(jq -s 'map(.success) | "\(min) \(max)"' -r "$OUT"/$set.pvtrack.*.json)
  fi
  printf '%.1f–%.1f' "$lo" "${hi:-$lo}"
}
{
  echo "suite: $LABEL (model $(basename "$MODEL"), $DRAWS draws${OPTIONS:+, $OPTIONS})"
  printf '%-34s %-22s %-13s %-13s %-13s %s\n' set "PVTrack S / P" "(range)" "points only" baseline "off target"
  for set in kitti "robot-*" pandaset; do
    case $set in
      kitti) name="KITTI-resim $KITTI_SCENES" ;;
      pandaset) name="PandaSet 1-2 (real)" ;;
      *) name="robot seeds ${ROBOT_SEEDS// /,} (21 scenes)" ;;
    esac
    off=$(mean .off_target_frames "$OUT"/$set.pvtrack.*.json)
    printf '%-34s %-22s %-13s %-13s %-13s %.1f\n' "$name" "$(row "$set" pvtrack)" "($(range "$set"))" \
      "$(row "$set" pvtrack-no-image | cut -d' ' -f1)" "$(row "$set" baseline | cut -d' ' -f1)" "$off"
  done
  printf '%-34s %-22s %-13s %-13s\n' "  of which crowd-crossing" "$(row "robot-crowd-crossing-*" pvtrack)" "" \
    "$(row "robot-crowd-crossing-*" pvtrack-no-image | cut -d' ' -f1)"
  suite() { # PATTERN: the suite mean of the three sets' Success
    echo "($(mean .success "$OUT"/kitti.$1.*.json) + $(mean .success "$OUT"/robot-*.$1.*.json) + $(mean .success "$OUT"/pandaset.$1.*.json)) / 3" | bc -l
  }
  printf 'suite mean: PVTrack %.1f, points only %.1f, baseline %.1f\n' "$(suite pvtrack)" "$(suite pvtrack-no-image)" "$(suite baseline)"
} | tee "$OUT/table.txt"
