#!/usr/bin/env bash
# All the tests on a fresh machine: the format checks (rustfmt, ruff), the Rust core
# (cargo test, no Python linked), the wheel (scripts/wheel.sh: the one abi3 wheel
# installs and runs the demo where there is no Rust) and the Python API (pytest against
# the installed package). .ci/run runs exactly this.
#
# Both cores stay busy, and nothing waits that need not: the Rust tests (the `ci` profile
# in Cargo.toml: dev without debug info, into target/ci) build and run beside setup.sh's
# release build of the extension (target/release: cargo locks each profile's folder on
# its own, so neither waits for the other), whose long tail is one core's work (the
# crate itself, codegen-units = 1 and LTO), and go on beside pytest, which starts as
# soon as the extension is installed and runs on every core (pytest-xdist), with the
# wheel check beside it. Their output is printed whole once they end.
set -euo pipefail
cd "$(dirname "$0")/.."
# Python writes the bytecode of what it imports (into .venv and the ignored __pycache__
# folders), so that each pytest worker and each `plastr` subprocess does not compile
# numpy, matplotlib and plastr from source again: an environment that sets
# PYTHONDONTWRITEBYTECODE (this machine's does) cost 2-3 CPU-seconds a process
unset PYTHONDONTWRITEBYTECODE
# where the time goes: each step's end, in seconds since the start
said() { echo "test.sh: $1 (${SECONDS} s)"; }
# a background step's end: wait for PID, print its LOG under HEADING, stop if it failed
joined() {
    local status=0
    wait "$1" || status=$?
    echo "--- $3 ---"
    cat "$2"
    if [ "$status" -ne 0 ]; then
        echo "test.sh: $4 failed (exit $status)" >&2
        exit "$status"
    fi
}
cargo fmt --check  # rustfmt.toml; `cargo fmt` fixes it
# pyrealsense2 (the test extra) loads the system's libusb-1.0, which a fresh machine may
# lack. grep without -q reads to the end: with -q, ldconfig could die of SIGPIPE and
# pipefail would take that for "missing".
if ! ldconfig -p | grep 'libusb-1\.0\.so\.0' >/dev/null; then
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && apt-get install -y -qq libusb-1.0-0
    else
        echo "test.sh: the RealSense tests need the system's libusb-1.0: sudo apt-get install libusb-1.0-0" >&2
        exit 1
    fi
fi
rust_log=$(mktemp)
wheel_log=$(mktemp)
# Every target of the workspace is built (--all-targets: the benchmarks' crate, benches/,
# and any example or integration test), so one that no longer compiles fails the test
# command; then the core's tests run. The benchmarks are built, not run: once each in
# criterion's test mode they cost 27 CPU-seconds at this profile's opt-level 0, and
# `cargo test --workspace --all-targets` (which runs them so, benches/walks.rs a short
# run) is how to run them as tests. Cargo's doc tests are left out: the core has no doc
# test that runs. At a lower priority (nice): the release build ahead of it is what
# pytest waits for, and what is left of it runs beside pytest, filling its gaps.
{
    nice -n 10 cargo test --locked --profile ci --workspace --all-targets --no-run &&
        nice -n 10 cargo test --locked --profile ci --workspace --lib --tests
} >"$rust_log" 2>&1 &
rust_tests=$!
wheel_check=
# a failed step stops the background checks too (kill fails harmlessly once they ended)
trap 'kill "$rust_tests" $wheel_check 2>/dev/null || true; rm -f "$rust_log" "$wheel_log"' EXIT
bash scripts/setup.sh test,ray,ros,view
said "set up"
.venv/bin/ruff check python tests scripts benches  # [tool.ruff] in pyproject.toml; `ruff check --fix` and
.venv/bin/ruff format --check python tests scripts benches  # `ruff format` fix them
said "format checked"
# the wheel setup.sh built (audited, tagged manylinux), beside the Rust tests and pytest
# (mostly pip and a 1-action demo in a fresh venv)
PLASTR_WHEEL=$(echo target/setup-wheels/plastr-*.whl) bash scripts/wheel.sh >"$wheel_log" 2>&1 &
wheel_check=$!
# the Ray, bag, coal and RealSense tests must run, not skip (pyrealsense2 needs libusb-1.0: .ci/run installs it)
export PLASTR_REQUIRE_RAY=1 PLASTR_REQUIRE_ROSBAGS=1 PLASTR_REQUIRE_PIN=1 PLASTR_REQUIRE_REALSENSE=1
# -n auto: one worker per core (pytest-xdist, in the test extra); --dist loadgroup: the
# tests of one xdist_group (those sharing an expensive module fixture) on one worker, so
# the fixture is built once; --durations: where the time goes
.venv/bin/python -m pytest -n auto --dist loadgroup --durations=20
said "pytest passed"
joined "$rust_tests" "$rust_log" "cargo test --locked --profile ci --workspace (every target built; ran beside the set-up and pytest)" "cargo test"
said "Rust tests passed"
joined "$wheel_check" "$wheel_log" "scripts/wheel.sh (ran beside the tests)" "the wheel check"
said "all passed"
