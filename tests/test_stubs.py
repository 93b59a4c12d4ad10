"""The hand-written stub python/plastr/_core.pyi matches the compiled module."""

import shutil
import subprocess
import sys

import pytest

pytest.importorskip("mypy")


def test_stubtest_passes():
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "plastr._core", "--concise"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_type_checks(tmp_path):
    if shutil.which("true") is None:
        pytest.skip("no POSIX tools")
    code = tmp_path / "use.py"
    code.write_text(
        "import plastr\n"
        "scene = plastr.scenarios.builtin(0)\n"
        "sim = plastr.Simulator(scene)\n"
        "r: plastr.SweepResult = sim.sweep((0.2, 0.2), (0.8, 0.5))\n"
        "x: float = sim.metrics().rmse + r.length\n"
    )
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", str(code)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_package_itself_passes_mypy_strict():
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "-p", "plastr"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
