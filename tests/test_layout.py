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


def test_the_simulator_lives_in_one_folder_and_the_bindings_mirror_the_core():
    rust = ROOT / "rust"
    assert {p.stem for p in (rust / "sim").glob("*.rs")} == {
        "mod",
        "grid",
        "trowel",
        "raster",
        "active",
        "simulator",
        "update",
        "spill",
        "scene",
        "metrics",
        "model",
        "fuzz",
    }
    # the simulator's tests in their own file, beside it
    assert [p.name for p in (rust / "sim" / "simulator").iterdir()] == ["tests.rs"]
    core_areas = {p.stem for p in rust.glob("*.rs")} | {p.name for p in rust.iterdir() if p.is_dir()}
    bindings = {p.stem for p in (rust / "python").glob("*.rs")} - {"mod", "convert", "errors"}
    assert bindings <= core_areas, bindings - core_areas


def test_there_is_one_proptest_corpus():
    corpora = [p for p in ROOT.rglob("*proptest-regressions*") if "target" not in p.parts]
    assert [p.relative_to(ROOT).as_posix() for p in corpora] == ["rust/sim/corpus.proptest-regressions"]
