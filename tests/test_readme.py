"""The README's Python example runs as written."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent


def blocks():
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_readme_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks()[0], "README.md", "exec"), {})
    assert (tmp_path / "wall.npz").exists()
    assert "Metrics(" in capsys.readouterr().out


def test_readme_robot_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = next(b for b in blocks() if "plan_motion" in b)
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.split()[:2] == ["True", "True"]
    assert (tmp_path / "sweep.script").read_text().count("movel(") == 3


def test_readme_sensing_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = next(b for b in blocks() if "run_closed_loop" in b)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "of the cells measured" in out and "Metrics(" in out
