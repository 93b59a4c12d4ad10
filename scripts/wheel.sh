#!/usr/bin/env bash
# The wheel check: build plastr's one abi3 wheel (CPython >= 3.9), install it into a
# fresh virtual environment whose PATH holds no cargo, rustc or maturin, and run the
# demo from it. scripts/test.sh runs it after setup.sh, so the wheel build finds the
# release build of `pip install .` in target/ and only packs it again.
# Usage: scripts/wheel.sh [python ...]   the interpreters to install it for (default python3)
# PLASTR_WHEEL=FILE.whl checks that wheel instead of building one (scripts/test.sh passes
# the one setup.sh built, with the same flags as here).
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] || set -- python3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Build with the maturin build backend, as `pip install .` does (release profile, the
# same target/); pip fetches maturin into an isolated build environment. The backend
# tags wheels plain `linux` unless told otherwise; `--compatibility pypi` makes maturin
# audit the extension and give the manylinux tag `maturin build --release` gives.
mkdir "$work/dist"
if [ -n "${PLASTR_WHEEL:-}" ]; then
    cp "$PLASTR_WHEEL" "$work/dist/"
else
    builder=python3
    [ -x .venv/bin/python ] && builder=.venv/bin/python
    "$builder" -m pip wheel --quiet --no-deps --wheel-dir "$work/dist" \
        --config-settings=build-args="--compatibility pypi" .
fi
wheels=("$work"/dist/*.whl)
if [ "${#wheels[@]}" -ne 1 ]; then
    echo "wheel.sh: expected one wheel, got: ${wheels[*]##*/}" >&2
    exit 1
fi
wheel=${wheels[0]}
case "${wheel##*/}" in
    plastr-*-cp39-abi3-*.whl) echo "wheel.sh: built ${wheel##*/}" ;;
    *)
        echo "wheel.sh: ${wheel##*/} is not a cp39-abi3 wheel" >&2
        exit 1
        ;;
esac

for python in "$@"; do
    # The interpreter itself, resolved while the full PATH still finds it (pyenv shims
    # need it). The venv links to it, and from here on PATH is the venv's bin alone: no
    # cargo, rustc or maturin (nor a C compiler) to fall back on.
    interpreter=$("$python" -c 'import os, sys; print(os.path.realpath(sys.executable))')
    venv="$work/venv-${interpreter##*/}"
    "$interpreter" -m venv "$venv"
    (
        export PATH="$venv/bin"
        hash -r
        for tool in cargo rustc maturin; do
            if command -v "$tool" >/dev/null; then
                echo "wheel.sh: $tool is on PATH ($PATH)" >&2
                exit 1
            fi
        done
        cd "$work" # away from the source tree: plastr must come from the venv
        # binary packages only: the wheel, and numpy, matplotlib and pillow from PyPI (or pip's cache)
        python -m pip install --quiet --disable-pip-version-check --no-compile --only-binary=:all: "$wheel"
        python - <<'PY'
import pathlib
import sys

import plastr
import plastr._core

core = pathlib.Path(plastr._core.__file__)
assert pathlib.Path(sys.prefix) in core.parents, f"plastr._core is not the venv's: {core}"
assert core.name.endswith(".abi3.so"), f"plastr._core is not the abi3 build: {core.name}"
print(f"wheel.sh: plastr {plastr.__version__} on Python {sys.version.split()[0]}, {core.name}")
PY
        plastr demo --actions 1 --out "$venv-demo"
        test -s "$venv-demo/table.md"
    )
    echo "wheel.sh: the wheel installs and runs the demo on ${interpreter##*/} without Rust"
done
