"""The hand-written stub python/plastr/_core.pyi matches the compiled module."""

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

import plastr

pytest.importorskip("mypy")


@pytest.mark.slow
def test_stubtest_passes(tmp_path):
    """The stub alone, in a package whose __init__ is empty: it imports nothing of
    plastr, and mypy would otherwise check the whole package to build it (the next test
    does that)."""
    stubs = tmp_path / "plastr"
    stubs.mkdir()
    shutil.copy(pathlib.Path(plastr.__file__).parent / "_core.pyi", stubs / "_core.pyi")
    (stubs / "__init__.pyi").write_text("")
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "plastr._core", "--concise"],
        capture_output=True,
        text=True,
        env={**os.environ, "MYPYPATH": str(tmp_path)},
    )
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.slow
def test_the_package_and_code_using_it_pass_mypy_strict(tmp_path):
    """One mypy run (one cache) checks both: the package itself (``-p plastr``) and a
    user's code typed against it."""
    if shutil.which("true") is None:
        pytest.skip("no POSIX tools")
    code = tmp_path / "use.py"
    code.write_text(
        "import plastr\n"
        "scene = plastr.scenarios.builtin(0)\n"
        "sim = plastr.Simulator(scene)\n"
        "r: plastr.SweepResult = sim.sweep((0.2, 0.2), (0.8, 0.5))\n"
        "x: float = sim.metrics().rmse + r.length\n"
        "y: int = sim.metrics().rmse  # the one error this file holds\n"
    )
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--cache-dir", "cache", "-p", "plastr", "-m", "use"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    errors = [line for line in r.stdout.splitlines() if ": error:" in line]
    # the package has no error, and the user's code only the one planted (so mypy did
    # read the user's code through the package's types)
    assert len(errors) == 1 and errors[0].startswith("use.py:6: error: Incompatible types"), r.stdout + r.stderr
    assert r.returncode == 1 and "Found 1 error in 1 file" in r.stdout, r.stdout + r.stderr
