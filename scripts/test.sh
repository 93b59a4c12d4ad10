#!/usr/bin/env bash
# All the tests on a fresh machine: the format checks (rustfmt, ruff), the Rust core
# (cargo test, no Python linked), the wheel (scripts/wheel.sh: the one abi3 wheel
# installs and runs the demo where there is no Rust) and the Python API (pytest against
# the installed package). .ci/run runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --check  # rustfmt.toml; `cargo fmt` fixes it
cargo test --locked
bash scripts/setup.sh test,ray,ros
.venv/bin/ruff check python tests scripts benches  # [tool.ruff] in pyproject.toml; `ruff check --fix` and
.venv/bin/ruff format --check python tests scripts benches  # `ruff format` fix them
bash scripts/wheel.sh  # right after setup.sh: the wheel reuses its release build in target/
export PLASTR_REQUIRE_RAY=1 PLASTR_REQUIRE_ROSBAGS=1  # the Ray and bag tests must run, not skip
.venv/bin/python -m pytest
