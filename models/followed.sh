#!/bin/bash
# The person the robot follows (track 0 of a robot scene), fused and points only: Success over the
# six draws of models/draws.sh (the model as it is and `--perturb 1e-5 --perturb-seed 1..5`), per
# seed, and their mean. The camera looks ahead, at this person; the scene's other tracklets are
# people crossing the robot's path. About 35 s on two cores for three seeds of crowd-crossing.
# Usage: models/followed.sh WORKDIR MODEL [SCENARIO]   (default crowd-crossing; SEEDS="1 2 3"
# by default, the folders as models/draws.sh makes them: WORKDIR/val/robot-S, val2/robot-S-N)
set -euo pipefail
WORK=${1:?usage: models/followed.sh WORKDIR MODEL [SCENARIO]}
MODEL=${2:?usage: models/followed.sh WORKDIR MODEL [SCENARIO]}
SCENARIO=${3:-crowd-crossing}
REPO=$(cd "$(dirname "$0")/.." && pwd)
export P=$REPO/target/release/pvtrack WORK MODEL SCENARIO
SEEDS=${SEEDS:-1 2 3}
scene() { if [ "$1" = 1 ]; then echo "$WORK/val/robot-$SCENARIO"; else echo "$WORK/val2/robot-$SCENARIO-$1"; fi; }
export -f scene
for seed in $SEEDS; do
  d=$(scene "$seed")
  [ -d "$d" ] || $P sim robot --scenario "$SCENARIO" --seed "$seed" --frames 100 --out "$d" >/dev/null
done
one() { # seed draw fused|points
  local extra=() ablate=()
  [ "$2" != 0 ] && extra=(--perturb 1e-5 --perturb-seed "$2")
  [ "$3" = points ] && ablate=(--ablate no-image)
  echo "$1 $3 $($P eval --data "$(scene "$1")" --scenes 0 --model "$MODEL" "${extra[@]}" "${ablate[@]}" \
    --json | jq '.tracklets[] | select(.track_id == 0) | .success')"
}
export -f one
for seed in $SEEDS; do for draw in 0 1 2 3 4 5; do for kind in fused points; do
  echo "$seed $draw $kind"
done; done; done | xargs -P2 -n3 bash -c 'one "$@"' _ | awk '
  { s[$1 " " $2] += $3 / 6; if (!($1 in seen)) { seen[$1] = 1; order[++n] = $1 } }
  END { printf "seed  fused  points  camera adds\n"
        for (i = 1; i <= n; i++) { k = order[i]; f = s[k " fused"]; p = s[k " points"]
          printf "%4s  %5.1f  %6.1f  %+5.1f\n", k, f, p, f - p; tf += f; tp += p }
        printf "mean  %5.1f  %6.1f  %+5.1f\n", tf / n, tp / n, (tf - tp) / n }'
