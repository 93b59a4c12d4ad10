#!/usr/bin/env bash
# The whole-wall study of docs/results.md ("A whole wall"): ten hand-applied
# 3.0 m x 2.5 m walls (seeds 100-109), strips and plastr station by station, in
# simulation; then walls 100-102 in the default simulated real world.
#   bash scripts/wall_study.sh [OUT]   (default wall-study/; rerun to resume)
set -euo pipefail
out="${1:-wall-study}"
py=.venv/bin/python
mkdir -p "$out/walls" "$out/walls3"
"$py" - "$out" <<'PY'
import sys
from plastr import scenarios
out = sys.argv[1]
for s in range(100, 110):
    scene = scenarios.hand_applied(s, work_width=3.0, work_height=2.5)
    scene.save(f"{out}/walls/wall-{s}.npz")
    if s < 103:
        scene.save(f"{out}/walls3/wall-{s}.npz")
PY
"$py" -m plastr.cli wall study --walls "$out/walls" --out "$out/sim" --planners strips,plastr,plastr-no-free-surplus
"$py" -m plastr.cli wall study --walls "$out/walls3" --out "$out/real" --planners strips,plastr --world real
