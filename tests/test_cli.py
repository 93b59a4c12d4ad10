import subprocess
import sys

import pytest

from plastr.cli import main


def test_demo_prints_metrics(capsys):
    assert main(["demo", "--passes", "1"]) == 0
    out = capsys.readouterr().out
    assert "initial" in out and "after pass 1" in out and "volume ledger" in out
    initial = next(line for line in out.splitlines() if line.startswith("initial")).split()
    after = next(line for line in out.splitlines() if line.startswith("after pass 1")).split()
    assert float(after[3]) > float(initial[1]) and float(after[5]) < float(initial[3])  # completed up, RMSE down


def test_demo_bad_arguments(capsys):
    assert main(["demo", "--scenario", "99"]) == 2
    assert "index 99 is outside" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["demo", "--passes", "0"])
    assert e.value.code == 2


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "plastr.cli", "demo", "--passes", "1"], capture_output=True, text=True)
    assert r.returncode == 0 and "after pass 1" in r.stdout
