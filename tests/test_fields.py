"""Every parameter set's field table (``plastr._core.field_tables()``, declared once in
the core with ``fields!``) is what its Python class or function exposes: exactly the
table's fields, with its defaults and its checks."""

import inspect
import pickle
import re
import subprocess
import sys
from pathlib import Path

import pytest

import plastr
from plastr import InvalidTypeError, InvalidValueError, _core

TABLES = _core.field_tables()
#: The tables bound as classes of their own.
CLASSES = {"Model": plastr.Model, "Trowel": plastr.Trowel, "Loop": plastr.Loop}
#: The sampling planners' tables, with the planner's own keywords after the table's.
PLANNERS = {
    "Pi2": (plastr.Pi2, {"threads": None, "preset": None}),
    "Elites": (plastr.Elites, {"threads": None, "off": ()}),
}
SCENE = plastr.scenarios.builtin(0, "margin")


def test_every_table_is_checked_here():
    assert set(TABLES) == set(CLASSES) | set(PLANNERS) | {"CameraErrors", "ScenarioSpec", "Family"}
    for name, table in TABLES.items():
        names = [f["name"] for f in table]
        assert names and len(set(names)) == len(names), name
        assert all(f["doc"] for f in table), f"{name}: every field has a doc line"


def _out_of_range(f):
    """A value of the field's kind that its check refuses (None: it has no check)."""
    if f["min"] is None:
        return None
    below = f["min"] - 1
    if f["kind"] == "int":
        return int(below) if below >= 0 else None  # a negative count is refused as a type of value, below
    if f["kind"] == "Tuple[float, float]":
        return (below, 0.5)
    return below


def _wrong_type(f):
    return {"bool": 1, "int": 1.5, "Tuple[float, float]": "ab", "str": 1}.get(f["kind"], "x")


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_the_class_exposes_exactly_the_table(name):
    cls, table = CLASSES[name], TABLES[name]
    names = [f["name"] for f in table]
    defaults = {f["name"]: f["default"] for f in table}
    obj = cls()
    # constructor keywords, in order, with the table's defaults
    sig = inspect.signature(cls)
    assert list(sig.parameters) == names
    assert {k: p.default for k, p in sig.parameters.items()} == defaults
    # attributes (with the table's doc), as_dict and repr: every field, nothing else
    for f in table:
        assert getattr(obj, f["name"]) == f["default"]
        assert getattr(cls, f["name"]).__doc__ == f["doc"]
    assert obj.as_dict() == defaults and list(obj.as_dict()) == names
    assert repr(obj) == f"{name}(" + ", ".join(f"{k}={v!r}" for k, v in defaults.items()) + ")"
    assert cls(**obj.as_dict()) == obj and cls(*defaults.values()) == obj
    # pickles, equality, hash and replace
    assert pickle.loads(pickle.dumps(obj)) == obj and type(pickle.loads(pickle.dumps(obj))) is cls
    assert hash(cls()) == hash(obj) and cls() == obj and obj != object()
    with pytest.raises(InvalidTypeError, match="unexpected keyword argument 'nonsense'"):
        cls(nonsense=1)
    with pytest.raises(InvalidTypeError, match="unexpected keyword argument 'nonsense'"):
        obj.replace(nonsense=1)
    with pytest.raises(AttributeError):
        setattr(obj, names[0], defaults[names[0]])


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_the_class_checks_each_field_as_the_table_says(name):
    cls, table = CLASSES[name], TABLES[name]
    for f in table:
        bad = _out_of_range(f)
        if bad is not None:
            with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
                cls(**{f["name"]: bad})
            with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
                cls().replace(**{f["name"]: bad})
        with pytest.raises(InvalidTypeError, match=re.escape(f["name"])):
            cls(**{f["name"]: _wrong_type(f)})
        if f["max"] is not None and f["max"] != float("inf"):
            # the upper bound is in range; replace changes that field alone
            top = int(f["max"]) if f["kind"] == "int" else (f["max"] if f["kind"] == "float" else None)
            if top is not None and f["name"] != "calibration_min_pairs" and f["name"] != "pitch_max":
                changed = cls().replace(**{f["name"]: top})
                assert getattr(changed, f["name"]) == top
                assert {k: v for k, v in changed.as_dict().items() if k != f["name"]} == {
                    k: v for k, v in cls().as_dict().items() if k != f["name"]
                }


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_the_planner_takes_and_shows_exactly_its_table(name):
    (cls, own), table = PLANNERS[name], TABLES[name]
    names = [f["name"] for f in table]
    defaults = {f["name"]: f["default"] for f in table}
    planner = cls(threads=1)
    # keywords: the table's with its defaults, then the planner's own
    sig = inspect.signature(cls)
    assert list(sig.parameters) == names + list(own)
    assert {k: p.default for k, p in sig.parameters.items()} == {**defaults, **own}
    for f in table:
        assert getattr(planner, f["name"]) == f["default"]
        assert getattr(cls, f["name"]).__doc__ == f["doc"]
    # repr: every field, then the planner's own settings, evaluating back
    shown = ", ".join(f"{k}={v!r}" for k, v in defaults.items())
    assert repr(planner).startswith(f"{name}({shown}, threads=1")
    again = eval(repr(planner), {name: cls})
    assert repr(again) == repr(planner)
    with pytest.raises(InvalidTypeError, match="unexpected keyword argument 'nonsense'"):
        cls(nonsense=1)
    for f in table:
        bad = _out_of_range(f)
        if bad is not None:
            with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
                cls(**{f["name"]: bad})
        with pytest.raises(InvalidTypeError, match=re.escape(f["name"])):
            cls(**{f["name"]: _wrong_type(f)})
        if f["kind"] == "str":
            with pytest.raises(InvalidValueError, match=f"{f['name']} must be '"):
                cls(**{f["name"]: "nonsense"})


def test_model_reads_old_records_and_fit_searches_the_tables_ranges():
    # a record's model dict (all fields, or the fields of an older release)
    assert plastr.Model(**{"b": None, "capacity": 1.0, "edge_spill": 0.0, "deposition": 1.0}) == plastr.Model()
    searched = {f["name"]: f["search"][:2] for f in TABLES["Model"] if f["search"] is not None}
    # every field is fitted, within its range, each by one of fit()'s methods
    assert plastr.real.calibration.FIT_RANGES == searched and set(searched) == set(plastr.Model().as_dict())
    methods = plastr.real.calibration.METHODS
    assert sorted(f for fields in methods.values() for f in fields) == sorted(searched)


def test_loop_keeps_its_own_methods_over_the_table():
    assert isinstance(plastr.Loop(), _core.Loop) and plastr.Loop.plain() == plastr.Loop.of("plain")
    assert plastr.Loop().replace(stop=False).parts == "fusion+calibrate+finish+camera"
    assert type(plastr.Loop().replace(stop=False)) is plastr.Loop


def test_the_world_takes_and_exposes_exactly_its_model_and_camera_tables():
    # the world's settings: its model's processes (b is its trowel's), its camera's errors
    table = [f for f in TABLES["Model"] if f["name"] != "b"] + TABLES["CameraErrors"]
    names = [f["name"] for f in table]
    world = _core.World(SCENE, "vertical-table-i")
    preset = plastr.WorldSpec("vertical-table-i").effects
    assert [n for n in names if getattr(world, n) == preset[n]] == names
    assert world.camera_tilt == TABLES["CameraErrors"][0]["default"] == 0.0
    for f in [*table, {"name": "seed", "kind": "int"}]:
        bad = _out_of_range(f) if "max" in f else None
        if bad is not None:
            with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
                _core.World(SCENE, **{f["name"]: bad})
        with pytest.raises(InvalidTypeError, match=re.escape(f["name"])):
            _core.World(SCENE, **{f["name"]: "x"})
    for nonsense in ("nonsense", "b"):
        with pytest.raises(InvalidTypeError, match=f"unexpected keyword argument '{nonsense}'"):
            _core.World(SCENE, **{nonsense: 1})
    assert _core.World(SCENE, seed=7).seed == 7
    # plastr.World spells the effects out for its users; they are the tables'
    keywords = inspect.signature(plastr.World).parameters
    assert [k for k in keywords if k in names] == names
    assert all(keywords[k].default is None for k in names)
    assert list(plastr.World(SCENE).effects) == names


def test_the_scenario_spec_and_family_are_their_tables():
    spec = TABLES["ScenarioSpec"]
    defaults = {f["name"]: f["default"] for f in spec}
    params = inspect.signature(plastr.scenarios.generate).parameters
    assert {k: params[k].default for k in defaults} == defaults
    for f in spec:
        with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
            _core.generate_scenario(1, **{f["name"]: _out_of_range(f)})
    family = TABLES["Family"]
    assert _core.paper_family() == {f["name"]: f["default"] for f in family}
    for f in family:
        with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
            _core.family_scenario(1, **{f["name"]: _out_of_range(f)})
        with pytest.raises(InvalidValueError, match=re.escape(f["error_name"])):
            _core.family_scenario(1, **{f["name"]: (0.5, 0.25)})  # lo > hi


def test_the_stub_is_what_the_tables_give():
    script = Path(__file__).resolve().parent.parent / "scripts" / "stub_fields.py"
    r = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
