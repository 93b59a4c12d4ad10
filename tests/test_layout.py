"""The house rules that keep the package easy to carry on: one version, folders that show
the system, no import cycles (Python modules, Python packages, Rust files), names that
explain themselves, and a CHANGELOG that says where every 0.1.0 path went."""

import ast
import importlib
import itertools
import pathlib
import re

import pytest

import plastr

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "python" / "plastr"

#: The package's layers, each importing only from those before it (docs/design.md,
#: "Layout"); "plastr" is the core's wrappers at the top.
LAYERS = ["plastr", "plastr.sensing", "plastr.real", "plastr.experiments", "plastr.robot", "plastr.wall", "plastr.cli"]


def test_the_version_is_written_once_in_cargo_toml():
    import importlib.metadata

    cargo = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert plastr.__version__ == plastr._core.__version__ == version == importlib.metadata.version("plastr")
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()
    # and the CHANGELOG says what it changed
    assert f"## {version} " in (ROOT / "CHANGELOG.md").read_text()


def _module_name(path, package=PACKAGE):
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(module, is_package, level, name):
    """The absolute module of ``from <level dots><name> import ...`` in ``module``."""
    if not level:
        return name
    parts = module.split(".")
    base = parts if is_package else parts[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def import_graph(package=PACKAGE):
    """Every import between the package's modules (``plastr.x`` -> ``plastr.y``), read
    with ``ast``: module-level, function-level and lazy (inside a module's
    ``__getattr__``), relative and absolute, in every nested package. A package's
    ``__init__`` only re-exports (checked), so it is no node: an import of a package or
    of a name from it is an edge to the module the name comes from. Returns (graph,
    inits): ``inits[pkg]`` the modules a package's ``__init__`` imports."""
    files = {_module_name(p, package): p for p in package.rglob("*.py")}
    packages = {_module_name(p, package) for p in package.rglob("__init__.py")}
    modules = set(files) - packages
    # what each package's __init__ takes from where: name -> module
    reexports, inits = {}, {pkg: set() for pkg in packages}
    for pkg in packages:
        for node in ast.parse(files[pkg].read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.level:
                base = _resolve(pkg, True, node.level, node.module)
                for a in node.names:
                    target = f"{base}.{a.name}" if f"{base}.{a.name}" in files else base
                    reexports[(pkg, a.asname or a.name)] = target
                    inits[pkg].add(target)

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
    for m in modules:
        for node in ast.walk(ast.parse(files[m].read_text())):
            if isinstance(node, ast.ImportFrom):
                base = _resolve(m, False, node.level, node.module)
                found = targets(base, [a.name for a in node.names]) if base else set()
            elif isinstance(node, ast.Import):
                found = set().union(*(targets(a.name) for a in node.names))
            else:
                continue
            graph[m] |= found - {m}
    return graph, inits


def find_cycle(graph):
    """One cycle as a list of nodes (first == last), or None."""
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


def _package_of(module):
    """The layer a module belongs to: its subpackage, or "plastr" for the top."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 2 else "plastr"


def package_graph(graph, inits):
    """The subpackages' imports of each other: a module's imports and a package's
    ``__init__``'s, between layers."""
    nodes = {_package_of(m) for m in graph}
    edges = {p: set() for p in nodes}
    for m, targets in graph.items():
        edges[_package_of(m)] |= {_package_of(t) for t in targets}
    for pkg, targets in inits.items():
        if pkg != "plastr":  # the top's __init__ gathers every layer for the user
            edges[pkg] |= {_package_of(t) for t in targets}
    return {p: e - {p} for p, e in edges.items()}


def test_the_package_imports_form_no_cycle():
    graph, inits = import_graph()
    assert len(graph) >= 40 and "plastr" not in graph and "plastr.real" not in graph
    # the graph sees what is there: the loop knows the world and the calibration ...
    assert {"plastr.real.world", "plastr.real.calibration"} <= graph["plastr.real.closed_loop"]
    # ... which know nothing of each other nor of the loop
    for a, b in [("world", "calibration"), ("calibration", "world"), ("world", "closed_loop")]:
        assert f"plastr.real.{b}" not in graph[f"plastr.real.{a}"], f"plastr.real.{a} imports plastr.real.{b}"
    assert "plastr.real.closed_loop" not in graph["plastr.real.calibration"]
    assert "plastr.experiments.driver" not in graph["plastr.experiments.records"] | graph["plastr.experiments.report"]
    # the calibration's files apart from its maths, which uses them
    assert "plastr.real.recordings" in graph["plastr.real.calibration"]
    assert "plastr.real.calibration" not in graph["plastr.real.recordings"]
    # function-level imports count: the driver imports the report inside a function
    assert "plastr.experiments.report" in graph["plastr.experiments.driver"]
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_subpackages_are_layers():
    graph, inits = import_graph()
    packages = package_graph(graph, inits)
    assert set(packages) == set(LAYERS)
    cycle = find_cycle(packages)
    assert cycle is None, "packages import each other: " + " -> ".join(cycle)
    for pkg, imported in packages.items():
        later = {p for p in imported if LAYERS.index(p) > LAYERS.index(pkg)}
        assert not later, f"{pkg} imports the later layers {sorted(later)}"
    # the layers do use each other: the robot loop writes an experiment's records
    assert "plastr.experiments" in packages["plastr.robot"] and "plastr.real" in packages["plastr.experiments"]


def test_the_cycle_finder_finds_a_lazy_import_cycle(tmp_path):
    # 0.1.0's loop -> calibration -> loop, through the moved-name shim's lazy import
    pkg = tmp_path / "plastr"
    (pkg / "real").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import real\n")
    (pkg / "real" / "__init__.py").write_text("from .closed_loop import Loop\n")
    (pkg / "real" / "closed_loop.py").write_text("from . import calibration\n\nclass Loop:\n    pass\n")
    (pkg / "real" / "calibration.py").write_text(
        "def __getattr__(name):\n    from .closed_loop import Loop\n\n    return Loop\n"
    )
    graph, _ = import_graph(pkg)
    assert find_cycle(graph) == ["plastr.real.calibration", "plastr.real.closed_loop", "plastr.real.calibration"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    # and across packages: a layer that imports a later one
    (pkg / "sensing").mkdir()
    (pkg / "sensing" / "__init__.py").write_text("")
    (pkg / "sensing" / "depth.py").write_text("from ..real.closed_loop import Loop\n")
    (pkg / "real" / "world.py").write_text("from ..sensing import depth\n")
    graph, inits = import_graph(pkg)
    assert find_cycle(package_graph(graph, inits)) == ["plastr.real", "plastr.sensing", "plastr.real"]


def test_init_only_reexports_and_no_module_has_a_moved_name_shim():
    for init in PACKAGE.rglob("__init__.py"):
        for node in ast.parse(init.read_text()).body:
            is_doc = isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
            is_all = isinstance(node, ast.Assign) and [t.id for t in node.targets] == ["__all__"]
            assert is_doc or is_all or isinstance(node, (ast.Import, ast.ImportFrom)), (init, ast.dump(node)[:80])
    for path in PACKAGE.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            assert not (isinstance(node, ast.FunctionDef) and node.name == "__getattr__"), path


def _one_apart(a, b):
    """True where ``a`` and ``b`` differ by one letter: one replaced, added or dropped."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        return sum(x != y for x, y in zip(a, b)) == 1
    short, long = sorted((a, b), key=len)
    return any(long[:i] + long[i + 1 :] == short for i in range(len(long)))


def test_no_two_modules_have_names_one_letter_apart():
    assert _one_apart("world", "worlds") and _one_apart("records", "record") and _one_apart("cell", "call")
    assert not _one_apart("cell", "cell") and not _one_apart("wall", "world")

    def close(names):
        return [(a, b) for a, b in itertools.combinations(sorted(names), 2) if _one_apart(a, b)]

    cli = PACKAGE / "cli"
    # the modules and packages, wherever they are; the command line's modules are named
    # as the commands users type (cli/experiment.py is `plastr experiment`), so they are
    # checked among themselves
    names = {p.stem for p in PACKAGE.rglob("*.py") if not p.stem.startswith("__") and cli not in p.parents}
    names |= {p.name for p in PACKAGE.iterdir() if p.is_dir() and not p.name.startswith("__")}
    assert close(names) == []
    assert close(p.stem for p in cli.glob("*.py")) == []


def test_the_folders_show_the_system():
    top = {p.name for p in PACKAGE.iterdir() if p.suffix == ".py" or (p.is_dir() and p.name != "__pycache__")}
    assert {p for p in top if not p.endswith(".py") and p != "data"} == {layer.split(".")[1] for layer in LAYERS[1:]}
    # the core's wrappers at the top, and only they
    assert {p for p in top if p.endswith(".py")} == {
        "__init__.py",
        "_args.py",
        "_files.py",
        "errors.py",
        "scene.py",
        "scenarios.py",
        "planners.py",
        "episode.py",
    }
    # one command, one module
    from plastr.cli import COMMANDS

    assert {m.__name__.rsplit(".", 1)[1] for m in COMMANDS.values()} | {"command_line", "options", "__init__"} == {
        p.stem for p in (PACKAGE / "cli").glob("*.py") if p.stem != "__main__"
    }


def _changelog_table(heading):
    text = (ROOT / "CHANGELOG.md").read_text()
    section = text.split(f"### {heading}\n", 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines() if line.startswith("|")]
    return rows[2:]  # the header and its rule


def test_every_moved_module_is_gone_from_its_old_path_and_at_its_new_one():
    moved = _changelog_table("Moved modules")
    assert len(moved) == 18
    for old, new in moved:
        old, new = old.strip("`"), new.strip("`")
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(old)
        assert importlib.import_module(new).__file__.endswith(new.replace(".", "/") + ".py")
        assert old.rsplit(".", 1)[1] not in plastr.__dict__


def test_the_removed_names_are_gone():
    removed = _changelog_table("Removed")
    assert len(removed) == 6
    assert not hasattr(plastr, "Plastr") and "Plastr" not in plastr.__all__
    from plastr.experiments import records
    from plastr.real import calibration, closed_loop, world

    for name in ("Loop", "OnSweep", "closed_loop", "run_closed_loop"):
        assert not hasattr(world, name) and hasattr(closed_loop, name)
    for name in ("record", "belief_scene"):
        assert not hasattr(calibration, name) and hasattr(closed_loop, name)
    assert not hasattr(records.Record, "__getitem__") and not hasattr(records.Record, "get")
    assert not hasattr(records, "episode_record") and hasattr(records.Record, "of")
    for name in ("arms", "calibration", "cameras", "cell", "loop", "safety", "stations", "trowel", "worlds"):
        assert name not in plastr.__all__
    assert {"real", "sensing", "robot", "wall", "experiments"} <= set(plastr.__all__)


def test_the_old_package_level_names_still_resolve():
    # modules that became packages keep their public names (CHANGELOG: "Modules that became packages")
    from plastr.robot import kinematics
    from plastr.sensing import depth, merge, readers
    from plastr.wall import by_station

    for module, package in [(kinematics, plastr.robot), (depth, plastr.sensing), (merge, plastr.sensing)]:
        for name in module.__all__:
            assert getattr(package, name) is getattr(module, name), (package.__name__, name)
    for name in readers.__all__:
        assert getattr(plastr.sensing, name) is getattr(readers, name)
    for name in by_station.__all__:
        assert getattr(plastr.wall, name) is getattr(by_station, name)
    assert plastr.wall.station_plan is by_station.station_plan
    assert plastr.Loop is plastr.real.closed_loop.Loop and plastr.run_closed_loop is plastr.real.run_closed_loop


# --- the Rust core


def _rust_module_path(path, rust):
    parts = list(path.relative_to(rust).with_suffix("").parts)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return tuple(parts)


def _code(source):
    """``source`` without comments and without its inline ``#[cfg(test)] mod tests { }``:
    a file's tests may use any other part of the core (a test compares planners)."""
    source = re.sub(r"//[^\n]*", "", source)
    for m in reversed(list(re.finditer(r"#\[cfg\(test\)\]\s*mod\s+\w+\s*\{", source))):
        depth, i = 1, m.end()
        while depth and i < len(source):
            depth += (source[i] == "{") - (source[i] == "}")
            i += 1
        source = source[: m.start()] + source[i:]
    return source


def _expand_use(tree):
    """``a::{b, c::{d, e}}`` -> [a::b, a::c::d, a::c::e] (each a list of names)."""
    tree = re.sub(r"\s+", "", tree)
    depth, start, head = 0, None, tree
    for i, ch in enumerate(tree):
        if ch == "{":
            if depth == 0:
                start = i
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                head, body = tree[:start], tree[start + 1 : i]
                parts, level, item = [], 0, ""
                for c in body:
                    level += (c == "{") - (c == "}")
                    if c == "," and level == 0:
                        parts.append(item)
                        item = ""
                    else:
                        item += c
                parts.append(item)
                prefix = head.rstrip(":").split("::") if head.rstrip(":") else []
                return [prefix + p for part in parts if part for p in _expand_use(part)]
    return [[n.split(" as ")[0] for n in head.split("::") if n and n != "self"]] if head else [[]]


def rust_file_graph(rust=ROOT / "rust"):
    """Which of the core's files uses which (``use`` trees and inline paths from
    ``crate::``, ``super::`` and ``self::``). A folder's ``mod.rs`` (and ``lib.rs``) is
    its facade: a name it re-exports with ``pub use`` resolves to the file it comes
    from, and the facades themselves are no nodes (a parent declares its children)."""
    files = {_rust_module_path(p, rust): p for p in rust.rglob("*.rs")}
    facades = {m for m, p in files.items() if p.stem in ("mod", "lib")}
    sources = {m: _code(p.read_text()) for m, p in files.items()}
    # what each facade re-exports: (facade, name) -> module path of the item's file
    reexported = {}
    for m in facades:
        for tree in re.findall(r"\bpub use\s+([^;]+);", sources[m]):
            for path in _expand_use(tree):
                if path and path[0] not in ("crate", "super", "self") and path[0] != "std":
                    reexported[(m, path[-1])] = m + tuple(path[:-1])

    def absolute(module, path):
        if path[0] == "crate":
            return path[1:]
        here = list(module)  # `self` is the module, each `super` its parent
        for head in path:
            if head == "super":
                here = here[:-1]
            elif head != "self":
                break
        return here + [p for p in path if p not in ("super", "self")]

    def resolve(path, seen=0):
        # the longest prefix that is a file, then through facades' re-exports
        for n in range(len(path), -1, -1):
            m = tuple(path[:n])
            if m in files:
                if m in facades and n < len(path) and (m, path[n]) in reexported and seen < 8:
                    return resolve(list(reexported[(m, path[n])]) + path[n:], seen + 1)
                return m
        return None

    graph = {m: set() for m in files if m not in facades}
    for m in graph:
        src = sources[m]
        paths = [p for tree in re.findall(r"\buse\s+([^;]+);", src) for p in _expand_use(tree)]
        code = re.sub(r"\buse\s+[^;]+;", "", src)
        paths += [p.split("::") for p in re.findall(r"(?<![\w$])(?:crate|super|self)(?:::\w+)+", code)]
        for path in paths:
            if not path or path[0] not in ("crate", "super", "self"):
                continue
            target = resolve(absolute(m, path))
            if target is not None and target != m and target not in facades:
                graph[m].add(target)
    return graph


def test_the_rust_files_form_no_circle():
    graph = rust_file_graph()
    named = {"/".join(m): {"/".join(t) for t in ts} for m, ts in graph.items()}
    # the graph sees what is there
    assert "sim/observer" in named["sim/update"] and "sim/observer" in named["sim/spill"]
    assert "sim/update" in named["sim/simulator"] and "sim/model" in named["real/world"]
    assert "python/convert" in named["python/fields"] and "python/fields" not in named["python/convert"]
    cycle = find_cycle(named)
    assert cycle is None, "Rust files use each other: " + " -> ".join(cycle)


def test_the_rust_circle_finder_finds_a_circle(tmp_path):
    # 0.1.0's sim/simulator.rs <-> sim/update.rs: the observer trait in the simulator
    (tmp_path / "sim").mkdir()
    (tmp_path / "lib.rs").write_text("pub mod sim;\n")
    (tmp_path / "sim" / "mod.rs").write_text("mod simulator;\nmod update;\npub use simulator::CellObserver;\n")
    (tmp_path / "sim" / "simulator.rs").write_text("use crate::sim::update::{Update};\npub trait CellObserver {}\n")
    (tmp_path / "sim" / "update.rs").write_text(
        "use crate::sim::CellObserver;\n// crate::nothing\n#[cfg(test)]\nmod tests {\n    use crate::sim::lib;\n}\n"
    )
    named = {"/".join(m): {"/".join(t) for t in ts} for m, ts in rust_file_graph(tmp_path).items()}
    assert named == {"sim/simulator": {"sim/update"}, "sim/update": {"sim/simulator"}}
    assert find_cycle(named) == ["sim/simulator", "sim/update", "sim/simulator"]


def test_the_rust_error_module_names_nothing_of_the_simulator():
    source = (ROOT / "rust" / "error.rs").read_text()
    assert "crate::" not in source and "super::" not in source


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
        "lift_off",
        "observer",
        "scene",
        "metrics",
        "material",
        "model",
        "fuzz",
    }
    # the simulator's tests in their own file, beside it
    assert [p.name for p in (rust / "sim" / "simulator").iterdir()] == ["tests.rs"]
    # the Python package's concerns, on both sides
    assert {p.stem for p in (rust / "real").glob("*.rs")} == {"mod", "world", "closed_loop", "fusion", "calibration"}
    assert {p.stem for p in (rust / "sensing").glob("*.rs")} == {"mod", "merge", "camera_error"}
    for area in ("real", "sensing", "robot"):
        assert (PACKAGE / area / "__init__.py").exists()
    # each binding file binds a core file or folder of the same name
    core = {_rust_module_path(p, rust) for p in rust.rglob("*.rs") if "python" not in p.parts}
    bindings = {_rust_module_path(p, rust / "python") for p in (rust / "python").rglob("*.rs")}
    assert bindings - {(), ("convert",), ("errors",)} <= core, bindings - core
    assert ("real", "world") in bindings and ("sensing",) in bindings


def test_there_is_one_proptest_corpus():
    corpora = [p for p in ROOT.rglob("*proptest-regressions*") if "target" not in p.parts]
    assert [p.relative_to(ROOT).as_posix() for p in corpora] == ["rust/sim/corpus.proptest-regressions"]
