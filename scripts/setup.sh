#!/usr/bin/env bash
# Creates .venv and builds + installs plastr into it (Rust extension via maturin).
# Usage: scripts/setup.sh [extras]   e.g. scripts/setup.sh test
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
echo "setup.sh: building plastr's Rust extension (cargo, release profile, into target/; minutes the first time) and installing it${extras:+ with [$extras]} into .venv"
# plastr's requirements, its extras' included, as pyproject.toml lists them (tomllib:
# Python >= 3.11), so that pip installs them while cargo builds the extension: the
# install is one core's work, the build's long tail too. Without tomllib one pip
# install does both in turn.
requirements=$(mktemp)
trap 'rm -f "$requirements"' EXIT
if .venv/bin/python - "$extras" >"$requirements" 2>/dev/null <<'PY'; then
import sys
import tomllib

with open("pyproject.toml", "rb") as f:
    project = tomllib.load(f)["project"]
print(*project["dependencies"], sep="\n")
for extra in filter(None, sys.argv[1].split(",")):
    print(*project["optional-dependencies"][extra], sep="\n")
PY
    wheels=target/setup-wheels
    rm -rf "$wheels"
    # --no-compile: pip would byte-compile every module of every package (ray's
    # thousands), a third of the install's time; Python compiles the ones imported
    .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-compile -r "$requirements" &
    requirements_installed=$!
    # Not --quiet: the Rust build takes minutes the first time, and pip's lines ("Building
    # wheel for plastr ...") show that it is under way rather than hung.
    .venv/bin/python -m pip wheel --disable-pip-version-check --no-deps --wheel-dir "$wheels" .
    wait "$requirements_installed"
    # --force-reinstall: a .venv set up before holds a plastr of the same version, which
    # pip would take for this one (with --no-deps only plastr is reinstalled)
    .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall --no-compile \
        "$wheels"/plastr-*.whl
    .venv/bin/python -m pip check
else
    .venv/bin/python -m pip install --disable-pip-version-check ".${extras:+[$extras]}"
fi
echo "setup.sh: plastr $(.venv/bin/python -c 'import plastr; print(plastr.__version__)') installed in .venv"
