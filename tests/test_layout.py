"""The house rules that keep the package easy to carry on: one version, no import cycles."""

import ast
import pathlib

import pytest

import plastr

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_the_version_is_written_once_in_cargo_toml():
    import importlib.metadata
    import re

    cargo = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert plastr.__version__ == plastr._core.__version__ == version == importlib.metadata.version("plastr")
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()


PACKAGE = ROOT / "python" / "plastr"


def _module_name(path):
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _moved_name_shim(node):
    """A module-level ``__getattr__`` that resolves moved names for one release: its
    imports are deprecation edges, not part of the layout."""
    return isinstance(node, ast.FunctionDef) and node.name == "__getattr__"


def import_graph():
    """Every import between the package's modules (``plastr.x`` -> ``plastr.y``), read
    with ``ast``: module-level and function-level, relative and absolute, in every
    nested package. A package's ``__init__`` only re-exports (checked), so it is no
    node: an import of ``plastr`` or of a name from it is an edge to the module the
    name comes from. Returns (graph, shims): the imports inside the moved-name
    ``__getattr__`` shims are kept apart in ``shims``."""
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    packages = {_module_name(p) for p in PACKAGE.rglob("__init__.py")}
    modules = set(files) - packages
    # what each package's __init__ takes from where: name -> module
    reexports = {}
    for pkg in packages:
        for node in ast.parse(files[pkg].read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.level:
                base = _resolve(pkg, True, node.level, node.module)
                for a in node.names:
                    reexports[(pkg, a.asname or a.name)] = f"{base}.{a.name}" if f"{base}.{a.name}" in files else base

    def targets(name, imported=()):
        found = set()
        for n in imported or [None]:
            full = f"{name}.{n}" if n else name
            if full in modules:
                found.add(full)
            elif name in modules:
                found.add(name)
            elif (name, n) in reexports:
                found.add(reexports[(name, n)])
        return {t for t in found if t in modules}

    graph = {m: set() for m in modules}
    shims = {m: set() for m in modules}
    for m in modules:
        tree = ast.parse(files[m].read_text())
        shim_nodes = {id(n) for top in tree.body if _moved_name_shim(top) for n in ast.walk(top)}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = _resolve(m, m in packages, node.level, node.module)
                found = targets(base, [a.name for a in node.names]) if base else set()
            elif isinstance(node, ast.Import):
                found = set().union(*(targets(a.name) for a in node.names))
            else:
                continue
            (shims if id(node) in shim_nodes else graph)[m] |= found - {m}
    return graph, shims


def _resolve(module, is_package, level, name):
    """The absolute module of ``from <level dots><name> import ...`` in ``module``."""
    if not level:
        return name
    parts = module.split(".")
    base = parts if is_package else parts[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def find_cycle(graph):
    """One import cycle as a list of modules (first == last), or None."""
    state = {}
    stack = []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                return stack[stack.index(n) :] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        stack.pop()
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_the_package_imports_form_no_cycle():
    graph, shims = import_graph()
    assert len(graph) >= 15 and "plastr.__init__" not in graph and "plastr" not in graph
    # the graph sees what is there: the loop knows the world and the calibration ...
    assert {"plastr.real.world", "plastr.real.calibration"} <= graph["plastr.real.closed_loop"]
    # ... which know nothing of each other nor of the loop
    for a, b in [("world", "calibration"), ("calibration", "world"), ("world", "loop"), ("calibration", "loop")]:
        assert f"plastr.{b}" not in graph[f"plastr.{a}"], f"plastr.{a} imports plastr.{b}"
    assert "plastr.experiments.driver" not in graph["plastr.experiments.records"] | graph["plastr.experiments.report"]
    # the calibration's files apart from its maths, which uses them
    assert (
        "plastr.real.recordings" in graph["plastr.real.calibration"]
        and "plastr.real.calibration" not in graph["plastr.real.recordings"]
    )
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)
    # the shims only point to where the names moved
    assert shims["plastr.real.world"] == shims["plastr.real.calibration"] == {"plastr.real.closed_loop"}


def test_the_cycle_finder_finds_a_cycle_and_a_function_level_import():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    graph, _ = import_graph()
    # experiment.py imports the report inside a function
    assert "plastr.experiments.report" in graph["plastr.experiments.driver"]


def test_init_only_reexports_and_shims_only_warn():
    for init in PACKAGE.rglob("__init__.py"):
        for node in ast.parse(init.read_text()).body:
            is_doc = isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
            is_all = isinstance(node, ast.Assign) and [t.id for t in node.targets] == ["__all__"]
            assert is_doc or is_all or isinstance(node, (ast.Import, ast.ImportFrom)), (init, ast.dump(node)[:80])
    for path in PACKAGE.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if _moved_name_shim(node):
                assert "DeprecationWarning" in ast.unparse(node), path


def test_the_rust_error_module_names_nothing_of_the_simulator():
    source = (ROOT / "rust" / "error.rs").read_text()
    assert "crate::" not in source and "super::" not in source


def test_moved_names_still_resolve_with_a_warning():
    import warnings

    import plastr.real.calibration
    import plastr.real.closed_loop
    import plastr.real.world

    for module, names in [
        (plastr.real.world, plastr.real.world._MOVED_TO_LOOP),
        (plastr.real.calibration, ("record", "belief_scene")),
    ]:
        for name in names:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                assert getattr(module, name) is getattr(plastr.real.closed_loop, name)
            assert [w.category for w in caught] == [DeprecationWarning], (module, name)
            assert f"plastr.real.closed_loop.{name}" in str(caught[0].message)
    with pytest.raises(AttributeError):
        plastr.real.world.no_such_name  # noqa: B018
    assert (
        plastr.Loop is plastr.real.closed_loop.Loop
        and plastr.run_closed_loop is plastr.real.closed_loop.run_closed_loop
    )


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
