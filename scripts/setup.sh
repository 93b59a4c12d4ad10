#!/usr/bin/env bash
# Creates .venv and builds + installs plastr into it (Rust extension via maturin).
# Usage: scripts/setup.sh [extras]   e.g. scripts/setup.sh test
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
python3 -m venv .venv
# uv (Astral's installer, from PyPI) installs the environment: the test extras are about
# 1 GB of wheels (Ray, Rerun, pinocchio, example-robot-data), which pip unpacks in 30
# CPU-seconds from its cache and uv links from its own in under 2; it also builds the
# wheel through maturin as pip does. It replaces pip only here: the wheel check
# (scripts/wheel.sh) installs with pip, as a user does.
.venv/bin/python -m pip install --quiet --disable-pip-version-check uv
uv=.venv/bin/uv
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
    # uv compiles no bytecode (pip would byte-compile every module of every package, ray's
    # thousands); Python compiles the ones imported
    "$uv" pip install --quiet --python .venv/bin/python -r "$requirements" &
    requirements_installed=$!
    # The one abi3 wheel, audited and tagged manylinux (`--compatibility pypi`, as
    # `maturin build --release` tags it): scripts/wheel.sh installs this one. Not --quiet:
    # the Rust build takes minutes the first time, and its lines show it under way.
    "$uv" build --wheel --out-dir "$wheels" --config-setting build-args="--compatibility pypi" .
    wait "$requirements_installed"
    # --reinstall: a .venv set up before holds a plastr of the same version, which uv
    # would take for this one (with --no-deps only plastr is reinstalled)
    "$uv" pip install --quiet --python .venv/bin/python --no-deps --reinstall "$wheels"/plastr-*.whl
    "$uv" pip check --python .venv/bin/python
else
    .venv/bin/python -m pip install --quiet --upgrade pip
    .venv/bin/python -m pip install --disable-pip-version-check ".${extras:+[$extras]}"
fi
echo "setup.sh: plastr $(.venv/bin/python -c 'import plastr; print(plastr.__version__)') installed in .venv"
