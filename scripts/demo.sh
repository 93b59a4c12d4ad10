#!/usr/bin/env bash
# The main job on a fresh machine: install plastr and run its demo on a simulated wall.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/plastr demo "$@"
