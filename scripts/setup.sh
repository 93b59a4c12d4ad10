#!/usr/bin/env bash
# Creates .venv and builds + installs plastr into it (Rust extension via maturin).
# Usage: scripts/setup.sh [extras]   e.g. scripts/setup.sh test
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
if [ -n "$extras" ]; then
    .venv/bin/python -m pip install --quiet ".[$extras]"
else
    .venv/bin/python -m pip install --quiet .
fi
