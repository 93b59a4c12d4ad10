"""What an experiment's folder holds, typed: its :class:`Settings` (``experiment.json``)
and one :class:`Record` per finished episode (a JSON line of ``episodes.jsonl``), and
the scenes and states they replay on. Shared by the experiment driver (which writes
them) and the reports (which draw them), so neither imports the other.

Both read every file earlier plastr versions wrote: keys added since (``world``,
``model``, ``loop``, ``actions_used``, ``world_spec``, ``raw_metrics``, ``camera_error``)
take the value those versions ran with (a "real" world without ``world_spec`` is the
default vertical world, :class:`plastr.real.world.WorldSpec` ``()``; no raw metrics and
no estimate of the camera's error: its maps were not corrected), and the true metrics of a line written
before the names said which (:data:`SOURCES`) are its ``metrics``.

Every output a person reads names a metric by where its value comes from
(:data:`SOURCES`, :func:`named`): ``true_rmse`` beside ``measured_rmse``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

from .. import scenarios
from .._core import CameraPlane, Model, Sweep, __version__
from .._files import atomic_write
from ..episode import MAX_ACTIONS, Episode
from ..errors import ExperimentError, InvalidTypeError, InvalidValueError, PlastrError
from ..planners import PlannerName
from ..real.closed_loop import Loop
from ..real.world import LEGACY_DEFAULT, WorldSpec
from ..scene import Scene

__all__ = [
    "EPISODES",
    "Settings",
    "Record",
    "StateMetrics",
    "SOURCES",
    "metric_name",
    "named",
    "named_all",
    "metric_of",
    "series_key",
    "series_of",
    "Key",
    "WORLDS",
    "load_records",
    "load_scene",
    "replay",
    "source_suite",
]

EPISODES = "episodes.jsonl"
#: "sim": the planner's own simulator; "real": the closed loop against the simulated
#: real world (:func:`plastr.real.closed_loop.run_closed_loop`)
WORLDS = ("sim", "real", "robot")
#: How an experiment's episodes end: after all their ``actions`` ("actions"), or, in
#: the "real" world, when the paper's real protocol says the measured result has
#: converged, ``actions`` at most ("converged": :func:`plastr.experiments.protocol.converged`).
ENDS = ("actions", "converged")

PathLike = Union[str, "os.PathLike[str]"]
#: (scenario, planner, seed): what identifies an episode in an experiment
Key = Tuple[str, str, int]


#: The source prefix of records written before there were two suites: those walls are
#: today's margin suite.
LEGACY_SOURCE = "builtin"


def _model_json(model: Optional[Model]) -> Optional[Dict[str, Any]]:
    return model.as_dict() if model is not None else None


def _model_of(doc: Any) -> Optional[Model]:
    # older files wrote the nominal model as null or left it out
    return Model(**doc) if doc else None


def _spec_of(doc: Any, world: str = "sim") -> Optional[WorldSpec]:
    # older files left it out: their real world was the default of their time, 0.2.0's
    if not doc:
        return WorldSpec(LEGACY_DEFAULT) if world == "real" else None
    return WorldSpec.from_json(doc)


def _world_spec(world: str, spec: Optional[WorldSpec]) -> Optional[WorldSpec]:
    """The world spec a setting of ``world`` holds: the "real" world's (None: the
    default :class:`WorldSpec` ``()``), none for "sim" (it has no world of its own)."""
    if world == "robot":  # plastr trowel: the simulated world it ran in, if any
        if spec is not None and not isinstance(spec, WorldSpec):
            raise InvalidTypeError(f"world_spec must be a plastr.WorldSpec, got {type(spec).__name__}")
        return spec
    if world != "real":
        if spec is not None:
            raise ExperimentError("a world spec is for the 'real' world; the 'sim' world is the planner's simulator")
        return None
    if spec is None:
        return WorldSpec()
    if not isinstance(spec, WorldSpec):
        raise InvalidTypeError(f"world_spec must be a plastr.WorldSpec, got {type(spec).__name__}")
    return spec


@dataclass(frozen=True)
class Settings:
    """The settings that decide every episode's results in an experiment, checked once
    here: sweeps per episode (``actions``), the ``world`` ("sim", "real", or "robot": a ``plastr trowel`` run), the
    ``model`` the planner's simulator runs under (None: Algorithm 1), the closed
    loop's parts (``loop``, as :meth:`plastr.Loop.of` reads them; None: the default
    ``Loop()``'s; always "plain" in the "sim" world, which has no measurements) and in
    the "real" world the world it is (``world_spec``, a :class:`plastr.real.world.WorldSpec`;
    None: the default vertical world).

    Each planner runs in the loop it was made for (:meth:`loop_for`): ``loop`` is the
    project's planner's (``plastr``, ``plastr-no-...``), ``paper_loop`` that of the
    planners made for the paper's loop (the baselines and PLASTR's Table II presets;
    None: ``"plain"``, the paper's ``Loop.plain()``). A folder written before
    ``paper_loop`` ran every planner in ``loop``, and reads so.

    Resuming an experiment needs equal settings (``==``); ``plastr``, the version that
    wrote them, is kept for people and not compared, so an upgrade resumes a study when
    nothing that decides its results changed."""

    # "says": how a message names the held value
    actions: int = field(default=20, metadata={"says": "{} actions per episode"})
    world: str = field(default="sim", metadata={"says": "the {} world"})
    model: Optional[Model] = field(default=None, metadata={"says": "the model {}"})
    loop: Optional[str] = field(default=None, metadata={"says": "the loop {}"})
    plastr: str = field(default=__version__, compare=False)
    world_spec: Optional[WorldSpec] = field(default=None, metadata={"says": "the world {}"})
    paper_loop: Optional[str] = field(default=None, metadata={"says": "the paper's planners' loop {}"})
    end: str = field(default="actions", metadata={"says": "the end rule {}"})

    def __post_init__(self) -> None:
        if self.end not in ENDS:
            raise ExperimentError(f"end must be one of {', '.join(ENDS)}, got {self.end!r}")
        if self.end == "converged" and self.world != "real":
            raise ExperimentError("end='converged' is the paper's real protocol: it needs the 'real' world's camera")
        a = self.actions
        if isinstance(a, bool) or not isinstance(a, int):
            raise InvalidTypeError(f"actions must be an int, got {type(a).__name__}")
        if not 1 <= a <= MAX_ACTIONS:
            raise ExperimentError(f"actions must lie in 1..{MAX_ACTIONS}, got {a}")
        if self.world not in WORLDS:
            raise ExperimentError(f"world must be one of {', '.join(WORLDS)}, got {self.world!r}")
        if self.model is not None and not isinstance(self.model, Model):
            raise InvalidTypeError(f"model must be a plastr.Model, got {type(self.model).__name__}")
        if self.world in ("real", "robot"):
            loop = (Loop() if self.loop is None else Loop.of(self.loop)).parts  # checked, in its one spelling
            paper = Loop.of("plain" if self.paper_loop is None else self.paper_loop).parts
        else:
            loop = paper = "plain"
        object.__setattr__(self, "loop", loop)
        object.__setattr__(self, "paper_loop", paper)
        object.__setattr__(self, "world_spec", _world_spec(self.world, self.world_spec))
        if not isinstance(self.plastr, str):
            raise InvalidTypeError(f"plastr (the version) must be text, got {type(self.plastr).__name__}")

    def to_json(self) -> Dict[str, Any]:
        """The settings as ``experiment.json`` holds them (the "sim" world's as they
        always were)."""
        doc = {
            "actions": self.actions,
            "world": self.world,
            "model": _model_json(self.model),
            "loop": self.loop,
            "plastr": self.plastr,
        }
        if self.world_spec is not None:
            doc["world_spec"] = self.world_spec.to_json()
        if self.world == "real":
            doc["paper_loop"] = self.paper_loop
        if self.end != "actions":
            doc["end"] = self.end
        return doc

    def loop_for(self, planner: str) -> str:
        """The loop ``planner`` runs in: ``paper_loop`` for the planners made for the
        paper's loop (the core's registry says which: ``PlannerName.paper_loop``),
        ``loop`` for the project's planner; "plain" in the "sim" world."""
        return str(self.paper_loop if PlannerName(planner).paper_loop else self.loop)

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> "Settings":
        """The settings of an ``experiment.json`` object; a file older than a setting
        gets the value it ran with. Raises ExperimentError if ``doc`` is not one."""
        try:
            loop = doc.get("loop", "plain")
            return cls(
                actions=doc["actions"],
                world=doc.get("world", "sim"),
                model=_model_of(doc.get("model")),
                loop=loop,
                plastr=doc.get("plastr", "unknown"),
                world_spec=_spec_of(doc.get("world_spec"), doc.get("world", "sim")),
                paper_loop=doc.get("paper_loop", loop),  # older: one loop for all planners
                end=doc.get("end", "actions"),
            )
        except (KeyError, TypeError, AttributeError, PlastrError) as e:
            raise ExperimentError(f"not a plastr experiment's settings ({type(e).__name__}: {e})") from None

    def differences(self, other: "Settings") -> List[str]:
        """What differs from ``other``, for a message: "the loop 'plain', not 'stop'"."""
        return [
            f"{f.metadata['says'].format(repr(getattr(self, f.name)))}, not {getattr(other, f.name)!r}"
            for f in dataclasses.fields(self)
            if f.compare and getattr(self, f.name) != getattr(other, f.name)
        ]


@dataclass(frozen=True)
class StateMetrics:
    """The metrics of one recorded state, as :class:`plastr.Metrics` has them."""

    completed_area: float
    v_norm: float
    rmse: float
    trowel_distance: float

    def as_dict(self) -> Dict[str, float]:
        """As :meth:`plastr.Metrics.as_dict`, and as the record's JSON holds it."""
        return dataclasses.asdict(self)

    @classmethod
    def of(cls, m: Any) -> "StateMetrics":
        """The metrics of a :class:`plastr.Metrics` or of their dict."""
        d = m if isinstance(m, Mapping) else m.as_dict()
        return cls(**{f.name: float(d[f.name]) for f in dataclasses.fields(cls)})


#: Where a metric's value comes from, the prefix of its name in every output a person
#: reads (the live view, a replay, the bags, a run's ``state.json``, the records, the
#: reports and their CSV): ``true_<metric>`` is the wall as it really is (the simulated
#: world's state; in the "sim" world the planner's simulator), ``measured_<metric>``
#: what the camera's map gives as the loop reads it (corrected by its estimate of the
#: camera's error, ``Loop.camera``), ``raw_<metric>`` what the camera's raw map gives;
#: ``<metric>`` one of :class:`StateMetrics`' fields. A new source is one more word
#: here. docs/design.md, "Metric names".
SOURCES = ("true", "measured", "raw")
#: The key a source's metrics had in files written before the names said which: the
#: truth was ``metrics``.
_OLD_KEYS = {"true": "metrics"}


def _source(source: str) -> str:
    if source not in SOURCES:
        raise InvalidValueError(f"a metric's source is one of {', '.join(SOURCES)}, got {source!r}")
    return source


def metric_name(source: str, metric: str) -> str:
    """The name of ``metric`` from ``source`` (:data:`SOURCES`): ``true_rmse``."""
    return f"{_source(source)}_{metric}"


def named(source: str, metrics: Any) -> Dict[str, float]:
    """``metrics`` (:class:`StateMetrics`, :class:`plastr.Metrics`, or a dict of values by
    metric name, as a CSV's in its units) under their names from ``source``
    (:data:`SOURCES`): ``{"true_completed_area": ..., "true_rmse": ...}``."""
    d = metrics if isinstance(metrics, Mapping) else StateMetrics.of(metrics).as_dict()
    return {metric_name(source, k): float(v) for k, v in d.items()}


def named_all(by_source: Mapping[str, Any]) -> Dict[str, float]:
    """Each source's metrics (``{"measured": m, "true": t}``; None: none) under their
    names (:func:`named`), in :data:`SOURCES`' order: what a view and a bag log."""
    for s in by_source:
        _source(s)
    out: Dict[str, float] = {}
    for s in SOURCES:
        if by_source.get(s) is not None:
            out.update(named(s, by_source[s]))
    return out


def metric_of(name: str) -> str:
    """The metric a name is of, its source dropped: ``rmse`` of ``true_rmse`` (a name
    without a source as it is)."""
    for s in SOURCES:
        if name.startswith(f"{s}_"):
            return name[len(s) + 1 :]
    return name


def series_key(source: str) -> str:
    """The key of a source's metrics, one a state, in a record's line and a run's
    ``state.json``: ``true_metrics``, ``measured_metrics``."""
    return f"{_source(source)}_metrics"


def series_of(doc: Mapping[str, Any], source: str) -> Optional[Any]:
    """A source's metrics in a record's line or a run's ``state.json`` (:func:`series_key`;
    a file written before the names said which held the truth as ``metrics``), None
    where it holds none."""
    got = doc.get(series_key(source))
    if got is None and source in _OLD_KEYS:
        got = doc.get(_OLD_KEYS[source])
    return got


@dataclass(frozen=True)
class Record:
    """One finished episode, what a line of ``episodes.jsonl`` holds: ``metrics[0]`` is
    the initial state and ``metrics[i]`` the state after action i (repeating the final
    state after a stop rule ended the episode at ``actions_used`` sweeps); the true
    metrics, the line's ``true_metrics`` (:data:`SOURCES`; ``metrics`` in lines written
    before)."""

    scenario: str
    source: str
    planner: str
    seed: int
    planner_seed: int
    actions: int
    world: str
    model: Optional[Model]
    metrics: Tuple[StateMetrics, ...]
    sweeps: Tuple[Sweep, ...]
    trowel_distance: float
    plan_seconds: float
    threads: int
    #: the plastr version that ran the episode
    plastr: str
    #: the closed loop's parts it ran in (:meth:`Settings.loop_for` its planner)
    loop: str = "plain"
    actions_used: int = -1
    #: the "real" world it ran in (None in the "sim" world)
    world_spec: Optional[WorldSpec] = None
    #: the metrics of each raw camera measurement, as ``metrics`` (the initial one, then
    #: after every action, padded), against the target the loop planned with; None in
    #: the "sim" world and in records older than them
    measured_metrics: Optional[Tuple[StateMetrics, ...]] = None
    #: how the episode ended (:data:`ENDS`: "converged", padded after it, where the
    #: protocol ended it)
    end: str = "actions"
    #: the metrics of each raw camera map, as ``measured_metrics``; None in the "sim"
    #: world and in records older than the loop's correction of the camera's error
    raw_metrics: Optional[Tuple[StateMetrics, ...]] = None
    #: the loop's last estimate of the camera's error (:class:`plastr.sensing.CameraPlane`),
    #: None where it made none (and in older records)
    camera_error: Optional[Any] = field(default=None, hash=False)

    def __post_init__(self) -> None:
        if self.actions_used < 0:
            object.__setattr__(self, "actions_used", len(self.sweeps))
        if self.world == "real" and self.world_spec is None:  # older records: the default world then
            object.__setattr__(self, "world_spec", WorldSpec(LEGACY_DEFAULT))

    @property
    def key(self) -> Key:
        return (self.scenario, self.planner, self.seed)

    @property
    def final(self) -> StateMetrics:
        return self.metrics[-1]

    @property
    def settings(self) -> Settings:
        """The experiment's settings the episode ran under as far as the record says
        (its version: ``plastr``): the loop it ran in as both loops."""
        return Settings(
            self.actions,
            self.world,
            self.model,
            self.loop,
            self.plastr,
            self.world_spec,
            paper_loop=self.loop,
            end=self.end,
        )

    def ran_under(self, settings: Settings) -> bool:
        """Whether this episode is one of an experiment with ``settings``: its actions,
        world, model and the loop those settings give its planner."""
        return (self.actions, self.world, self.model, self.world_spec, self.loop, self.end) == (
            settings.actions,
            settings.world,
            settings.model,
            settings.world_spec,
            settings.loop_for(self.planner),
            settings.end,
        )

    @classmethod
    def of(
        cls,
        ep: Episode,
        scenario: str,
        source: str,
        planner: str,
        seed: int,
        planner_seed: int,
        settings: Settings,
        threads: int,
    ) -> "Record":
        """The record of episode ``ep``, run under ``settings``."""
        return cls(
            scenario=scenario,
            source=source,
            planner=planner,
            seed=seed,
            planner_seed=planner_seed,
            actions=settings.actions,
            world=settings.world,
            model=settings.model,
            metrics=tuple(StateMetrics.of(m) for m in ep.metrics),
            sweeps=tuple(ep.sweeps),
            trowel_distance=ep.trowel_distance,
            plan_seconds=ep.plan_seconds,
            threads=threads,
            plastr=__version__,
            loop=settings.loop_for(planner),
            actions_used=ep.actions_used,
            world_spec=settings.world_spec,
            measured_metrics=None
            if ep.measured_metrics is None
            else tuple(StateMetrics.of(m) for m in ep.measured_metrics),
            end=settings.end,
            raw_metrics=None if ep.raw_metrics is None else tuple(StateMetrics.of(m) for m in ep.raw_metrics),
            camera_error=ep.camera_error,
        )

    def to_json(self) -> Dict[str, Any]:
        """The record as its JSON line holds it (the keys in the order plastr always
        wrote them, then those of the "real" world added since; each source's metrics
        under :func:`series_key`)."""
        doc = {
            "scenario": self.scenario,
            "source": self.source,
            "planner": self.planner,
            "seed": self.seed,
            "planner_seed": self.planner_seed,
            "actions": self.actions,
            "world": self.world,
            "model": _model_json(self.model),
            series_key("true"): [m.as_dict() for m in self.metrics],
            "sweeps": [list(s.as_tuple()) for s in self.sweeps],
            "trowel_distance": self.trowel_distance,
            "plan_seconds": self.plan_seconds,
            "threads": self.threads,
            "plastr": self.plastr,
            "loop": self.loop,
            "actions_used": self.actions_used,
        }
        if self.world_spec is not None:
            doc["world_spec"] = self.world_spec.to_json()
        if self.measured_metrics is not None:
            doc[series_key("measured")] = [m.as_dict() for m in self.measured_metrics]
        if self.end != "actions":
            doc["end"] = self.end
        if self.raw_metrics is not None:
            doc[series_key("raw")] = [m.as_dict() for m in self.raw_metrics]
        if self.camera_error is not None:
            doc["camera_error"] = dict(self.camera_error.as_dict())
        return doc

    @property
    def raw_final(self) -> Optional[StateMetrics]:
        """The last raw map's metrics (None without them)."""
        return self.raw_metrics[-1] if self.raw_metrics else None

    @property
    def measured_final(self) -> Optional[StateMetrics]:
        """The last measurement's metrics (None without measurements)."""
        return self.measured_metrics[-1] if self.measured_metrics else None

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> "Record":
        """The record of a JSON object written by any plastr version; raises ValueError,
        KeyError or TypeError if ``doc`` is not one."""
        if not isinstance(doc, Mapping):
            raise TypeError(f"a record is a JSON object, got {type(doc).__name__}")
        sweeps = tuple(Sweep((s[0], s[1]), (s[2], s[3])) for s in doc["sweeps"])
        true, measured, raw = series_of(doc, "true"), series_of(doc, "measured"), series_of(doc, "raw")
        plane = doc.get("camera_error")
        if true is None:
            raise KeyError(series_key("true"))
        return cls(
            scenario=str(doc["scenario"]),
            source=str(doc["source"]),
            planner=str(doc["planner"]),
            seed=int(doc["seed"]),
            planner_seed=int(doc["planner_seed"]),
            actions=int(doc["actions"]),
            world=str(doc.get("world", "sim")),
            model=_model_of(doc.get("model")),
            metrics=tuple(StateMetrics.of(m) for m in true),
            sweeps=sweeps,
            trowel_distance=float(doc["trowel_distance"]),
            plan_seconds=float(doc["plan_seconds"]),
            threads=int(doc["threads"]),
            plastr=str(doc["plastr"]),
            loop=str(doc.get("loop", "plain")),
            actions_used=int(doc.get("actions_used", len(sweeps))),
            world_spec=_spec_of(doc.get("world_spec"), str(doc.get("world", "sim"))),
            measured_metrics=None if measured is None else tuple(StateMetrics.of(m) for m in measured),
            end=str(doc.get("end", "actions")),
            raw_metrics=None if raw is None else tuple(StateMetrics.of(m) for m in raw),
            camera_error=None if plane is None else CameraPlane(**plane),
        )


def source_suite(source: str) -> Optional[str]:
    """The built-in suite of a job's ``source`` (``paper:7`` -> ``paper``), None for a file."""
    prefix, colon, index = source.partition(":")
    if colon and index.isdigit():
        if prefix == LEGACY_SOURCE:
            return "margin"
        if prefix in scenarios.SUITES:
            return prefix
    return None


def load_scene(source: str) -> Scene:
    """The scene of a job's ``source``: ``<suite>:<index>`` or a scenario file."""
    suite = source_suite(source)
    if suite is not None:
        return scenarios.builtin(int(source.partition(":")[2]), suite)
    return Scene.load(source)


def replay(record: Record, scene: Optional[Scene] = None) -> Any:
    """A fresh state to replay ``record``'s sweeps on (``sweep``, ``metrics``,
    ``elevation``, ``target_height``): the simulator, or for a real-world record the
    world it ran in (``record.world_spec``) with its seed, which reproduces the
    recorded true states exactly."""
    scene = scene or load_scene(record.source)
    if record.world == "real":
        return (record.world_spec or WorldSpec()).world(scene, seed=record.planner_seed)
    from .._core import Simulator

    return Simulator(scene, model=record.model)


def load_records(out: PathLike) -> List[Record]:
    """The finished episodes of the experiment in ``out`` (empty when there is none).
    A last line cut short by a crash is not an episode and is dropped from the file."""
    path = Path(out) / EPISODES
    if not path.exists():
        return []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    records: List[Record] = []
    good = 0  # bytes of complete, valid lines
    for n, line in enumerate(lines):
        last = n == len(lines) - 1
        if not line.strip():
            good += len(line) + (0 if last else 1)
            continue
        try:
            if last:
                raise ValueError  # a line without its newline was cut short
            rec = Record.from_json(json.loads(line))
        except (ValueError, KeyError, TypeError, IndexError, PlastrError):
            if last:
                break
            raise ExperimentError(
                f"{path}: line {n + 1} is not an episode record; the file was changed by hand?"
            ) from None
        records.append(rec)
        good += len(line) + 1
    if good < len(raw):  # drop the torn tail so appends start on a fresh line
        atomic_write(path, raw[:good])
    return records
