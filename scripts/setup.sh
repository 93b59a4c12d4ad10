#!/usr/bin/env bash
# Creates .venv and builds + installs plastr into it (Rust extension via maturin).
# Usage: scripts/setup.sh [extras]   e.g. scripts/setup.sh test
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
# Not --quiet: the Rust build takes minutes the first time, and pip's lines ("Building
# wheel for plastr ...") show that it is under way rather than hung.
echo "setup.sh: building plastr's Rust extension (cargo, release profile, into target/; minutes the first time) and installing it${extras:+ with [$extras]} into .venv"
.venv/bin/python -m pip install --disable-pip-version-check ".${extras:+[$extras]}"
echo "setup.sh: plastr $(.venv/bin/python -c 'import plastr; print(plastr.__version__)') installed in .venv"
