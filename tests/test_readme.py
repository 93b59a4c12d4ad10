"""The README's Python examples run as written, the docs' relative links resolve, and the
suite statistics in docs/results.md are what their command prints."""

import pathlib
import re
import tempfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def blocks(path=ROOT / "README.md", lang="python"):
    return re.findall(rf"```{lang}\n(.*?)```", path.read_text(), re.S)


def run_in_empty_folder(code, folder, monkeypatch):
    """Runs a README block with the working directory an empty folder, which it must
    leave empty: the examples write to a temporary folder of their own (under
    ``folder``/tmp here, so the test leaves nothing behind)."""
    cwd, tmp = folder / "cwd", folder / "tmp"
    cwd.mkdir()
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.chdir(cwd)
    names = {}
    exec(compile(code, "README.md", "exec"), names)
    assert not list(cwd.iterdir()), "a README example wrote into the working directory"
    return names


def test_readme_example_runs(tmp_path, monkeypatch, capsys):
    names = run_in_empty_folder(blocks()[0], tmp_path, monkeypatch)
    assert (names["folder"] / "wall.npz").exists()
    assert "Metrics(" in capsys.readouterr().out


def test_readme_robot_example_runs(tmp_path, monkeypatch, capsys):
    code = next(b for b in blocks() if "plan_motion" in b)
    names = run_in_empty_folder(code, tmp_path, monkeypatch)
    assert capsys.readouterr().out.split()[:2] == ["True", "True"]
    assert names["script"].read_text().count("movel(") == 3


def test_readme_sensing_example_runs(tmp_path, monkeypatch, capsys):
    code = next(b for b in blocks() if "run_closed_loop" in b)
    run_in_empty_folder(code, tmp_path, monkeypatch)
    out = capsys.readouterr().out
    assert "of the cells measured" in out and "Metrics(" in out


def anchors(path):
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    heads = re.findall(r"^#+ (.*)$", text, re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


@pytest.mark.parametrize("doc", DOCS, ids=[p.name for p in DOCS])
def test_relative_links_resolve(doc):
    text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links
    for link in links:
        if re.match(r"[a-z]+:", link):
            continue
        target, _, anchor = link.partition("#")
        path = (doc.parent / target).resolve() if target else doc
        assert path.exists(), f"{doc.name}: {link}"
        if anchor:
            assert anchor in anchors(path), f"{doc.name}: {link}"


def test_the_suite_statistics_in_results_md_are_what_the_command_prints(capsys):
    results = ROOT / "docs" / "results.md"
    code = next(b for b in blocks(results) if "scenarios.suite" in b)
    text = results.read_text()
    printed = re.search(r"```python\n" + re.escape(code) + r"```.*?```text\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/results.md", "exec"), {})
    assert capsys.readouterr().out == printed
