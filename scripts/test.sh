#!/usr/bin/env bash
# All the tests on a fresh machine: the format checks (rustfmt, ruff), the Rust core
# (cargo test, no Python linked) and the Python API (pytest against the installed
# package). .ci/run runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --check  # rustfmt.toml; `cargo fmt` fixes it
cargo test --locked
bash scripts/setup.sh test,ray,ros
.venv/bin/ruff check python tests scripts benches  # [tool.ruff] in pyproject.toml; `ruff check --fix` and
.venv/bin/ruff format --check python tests scripts benches  # `ruff format` fix them
export PLASTR_REQUIRE_RAY=1 PLASTR_REQUIRE_ROSBAGS=1  # the Ray and bag tests must run, not skip
.venv/bin/python -m pytest
