#!/bin/bash
# One row of the README's "mean of six runs" figures: MODEL with the given `pvtrack eval` options,
# over the six draws of models/draws.sh (as it is and five weight perturbations; KITTI-resim
# scene 17 and the 21 robot scenes). Prints "KITTI-resim mean (range) | the seven scenario means |
# robot mean"; about 80 s on two cores.
# Usage: models/mean-of-six.sh WORKDIR MODEL [EVAL OPTIONS...]   (as for models/draws.sh)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/draws.sh" "$@" | awk '
  { k += $2; if (NR == 1 || $2 < kmin) kmin = $2; if (NR == 1 || $2 > kmax) kmax = $2
    for (i = 3; i <= 9; i++) { s[i] += $i; r += $i / 7 } }
  END { printf "%.1f (%.1f–%.1f) |", k / NR, kmin, kmax
        for (i = 3; i <= 9; i++) printf " %.1f", s[i] / NR
        printf " | %.1f\n", r / NR }'
