#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job: predict where a
# default throw lands.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/deps.sh"
"$root/scripts/build.sh"

echo
echo "== intercept predict: a ball thrown from (0, 0, 2) m at (4, 0, 3) m/s, paper's ball, Morrison drag, rk4 =="
"$root/build/bin/intercept" predict --position 0,0,2 --velocity 4,0,3
echo
echo "== the same throw with the paper's Euler update (Eq. 6, dt 10 ms) =="
"$root/build/bin/intercept" predict --position 0,0,2 --velocity 4,0,3 --integrator paper-euler --dt 0.01
