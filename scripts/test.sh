#!/usr/bin/env bash
# All the tests on a fresh machine: the Rust core (cargo test, no Python linked) and the
# Python API (pytest against the installed package). .ci/run runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --locked
bash scripts/setup.sh test,ray
export PLASTR_REQUIRE_RAY=1  # the Ray executor test must run, not skip
.venv/bin/python -m pytest
