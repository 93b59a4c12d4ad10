"""The house rules that keep the package easy to carry on: one version, no import cycles."""

import pathlib

import plastr

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_the_version_is_written_once_in_cargo_toml():
    import importlib.metadata
    import re

    cargo = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert plastr.__version__ == plastr._core.__version__ == version == importlib.metadata.version("plastr")
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()


def test_records_and_reports_do_not_import_the_experiment_driver():
    import ast

    for name in ("records.py", "report.py"):
        tree = ast.parse((ROOT / "python" / "plastr" / name).read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert "experiment" not in imported, name
