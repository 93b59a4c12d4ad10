"""Experiments: every (scenario, planner, seed) episode of a study, resumable, run on
local worker processes or a Ray cluster, and reported like the paper's Table III and
Fig. 7.

An experiment lives in one output folder:

- ``experiment.json``: the settings every episode shares, those that decide its
  results (:class:`plastr.experiments.records.Settings`: actions, world, model, loop).
- ``episodes.jsonl``: one JSON line per finished episode, appended and synced as soon
  as the episode ends, so a crash loses nothing finished. A re-run with the same
  folder skips the episodes it holds and runs the rest.
- ``results.csv``, ``table.md``, ``convergence.png`` and ``progress-<planner>.png``:
  derived from ``episodes.jsonl`` once every episode is done (see :mod:`plastr.experiments.report`),
  each written to a temporary file and renamed, so none is ever half-written.

An episode depends only on its scenario, planner, seed and settings, never on
the executor, the worker or the thread count, so results do not depend on how they
were run. The random streams of an episode's planner are seeded from the episode's
seed and its scenario's name together (:func:`planner_seed`), so the random baseline
does not draw the same sweeps on every wall; the deterministic baselines (high-to-low,
strips) ignore the seed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, Generator, Iterable, List, Optional, Sequence, Tuple, Union

from .. import scenarios
from .._core import Model
from .._files import atomic_write
from ..episode import run_episode
from ..errors import ExperimentError, InvalidTypeError, PlastrError
from ..planners import PLANNERS, is_planner, planner
from ..real.closed_loop import Loop, run_closed_loop
from ..real.world import WorldSpec
from ..scene import Scene
from . import protocol
from .records import (  # WORLDS: kept where it was defined before records.Settings
    EPISODES,
    WORLDS,  # noqa: F401
    Key,
    Record,
    Settings,
    load_records,
    load_scene,
    replay,
    source_suite,
)

__all__ = [
    "Job",
    "Experiment",
    "Settings",
    "planner_seed",
    "run_experiment",
    "run_job",
    "resolve_scenarios",
    "parse_seeds",
    "load_records",
    "load_scene",
    "replay",
    "EPISODES",
    "SETTINGS",
    "DEFAULT_PLANNERS",
]

SETTINGS = "experiment.json"
DEFAULT_PLANNERS: Tuple[str, ...] = tuple(PLANNERS)
EXECUTORS = ("local", "ray")
#: ``--scenarios builtin`` and ``builtin-07`` name the default suite (the paper's), as
#: before there were two suites. (A record's *source* ``builtin:7`` is older than the
#: split and names a margin wall: :data:`plastr.experiments.records.LEGACY_SOURCE`.)
DEFAULT_WORD = "builtin"
#: More seeds than this per experiment is a mistake (a million episodes per planner).
MAX_SEEDS = 1_000_000

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Job:
    """One episode to run: ``planner`` on the scenario ``source`` under the
    experiment's ``settings`` (:class:`Settings`: actions, world, model, loop).
    ``scenario`` is its name in the results: ``paper-07``, ``margin-07`` (the built-in
    suites) or the file's stem; ``source`` is ``paper:7``, ``margin:7`` or the file."""

    scenario: str
    source: str
    planner: str
    seed: int
    settings: Settings = Settings()

    def __post_init__(self) -> None:
        if not isinstance(self.settings, Settings):
            raise InvalidTypeError(
                f"settings must be a plastr.experiments.driver.Settings, got {type(self.settings).__name__}"
            )

    @property
    def key(self) -> Key:
        return (self.scenario, self.planner, self.seed)

    # the settings' parts, as a Job had them before they were one Settings
    @property
    def actions(self) -> int:
        return self.settings.actions

    @property
    def world(self) -> str:
        return self.settings.world

    @property
    def model(self) -> Optional[Model]:
        return self.settings.model

    @property
    def loop(self) -> str:
        """The loop its planner runs in (:meth:`Settings.loop_for`)."""
        return self.settings.loop_for(self.planner)


def worker_count(workers: Optional[int]) -> int:
    """The local processes to run in: ``workers``, None for one per core."""
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise InvalidTypeError(f"workers must be an int, got {type(workers).__name__}")
    if workers < 1:
        raise ExperimentError(f"workers must be at least 1, got {workers}")
    return workers


def planner_names(planners: Union[str, Sequence[str]]) -> List[str]:
    """The planners of ``planners`` (comma-separated, or a list), stripped, each once, in
    order; ExperimentError where none is given or one is unknown."""
    names = [n.strip() for n in planners.split(",")] if isinstance(planners, str) else [n.strip() for n in planners]
    names = [n for n in names if n]
    if not names:
        raise ExperimentError("no planners given")
    for n in names:
        if not is_planner(n):
            raise ExperimentError(f"unknown planner {n!r}; known: {', '.join(PLANNERS)}")
    return list(dict.fromkeys(names))


def planner_seed(scenario: str, seed: int) -> int:
    """The planner seed of an episode: a stable 64-bit hash of (scenario name, seed)."""
    digest = hashlib.blake2b(f"{scenario}\0{seed}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little")


def make_planner(name: str, seed: int, threads: Optional[int] = None) -> Any:
    """The planner ``name`` of an episode with planner seed ``seed``, as experiments make
    it: the core's registry gives the seed to those that take one and ``threads`` to
    those that plan on threads (None: their default)."""
    return planner(name, seed=seed, threads=threads)


def run_job(job: Job, threads: int = 1) -> Record:
    """Runs one episode and returns its record (what ``episodes.jsonl`` holds)."""
    seed = planner_seed(job.scenario, job.seed)
    planner = make_planner(job.planner, seed, threads)
    s = job.settings
    if s.world == "real":
        scene = load_scene(job.source)
        world = (s.world_spec or WorldSpec()).world(scene, seed=seed)
        until = protocol.converged if s.end == "converged" else None
        ep = run_closed_loop(
            scene, planner, actions=s.actions, world=world, model=s.model, loop=Loop.of(job.loop), until=until
        )
    else:
        ep = run_episode(load_scene(job.source), planner, actions=s.actions, model=s.model)
    return Record.of(ep, job.scenario, job.source, job.planner, job.seed, seed, s, threads)


def _builtin_name(item: str) -> Optional[Tuple[str, int]]:
    """(suite, index) of a built-in wall's name: ``paper-07``, ``margin-7``, or
    ``builtin-07`` for the default suite; None for anything else."""
    prefix, dash, index = item.partition("-")
    if not (dash and index.isdigit()):
        return None
    if prefix == DEFAULT_WORD:
        return scenarios.DEFAULT_SUITE, int(index)
    return (prefix, int(index)) if prefix in scenarios.SUITES else None


def resolve_scenarios(
    spec: Union[str, PathLike, Sequence[str]] = scenarios.DEFAULT_SUITE, count: Optional[int] = None
) -> List[Tuple[str, str]]:
    """(name, source) of every scenario of ``spec``, checked: a built-in suite
    (``"paper"``, ``"margin"``; ``"builtin"`` is the default suite, paper), a folder of
    scenario ``.npz`` files (sorted by name), or a list of built-in names (``paper-07``,
    ``margin-07``) and ``.npz`` paths. ``count`` keeps the first ``count``."""
    if count is not None:
        if isinstance(count, bool) or not isinstance(count, int):
            raise InvalidTypeError(f"count must be an int, got {type(count).__name__}")
        if count < 1:
            raise ExperimentError(f"count must be at least 1, got {count}")
    found: List[Tuple[str, str]]
    if isinstance(spec, str) and (spec in scenarios.SUITES or spec == DEFAULT_WORD):
        suite = scenarios.DEFAULT_SUITE if spec == DEFAULT_WORD else spec
        n = scenarios.COUNT if count is None else count
        if n > scenarios.COUNT:
            raise ExperimentError(f"count {n} exceeds the {scenarios.COUNT} walls of the {suite} suite")
        return [(f"{suite}-{i:02d}", f"{suite}:{i}") for i in range(n)]
    if isinstance(spec, (str, os.PathLike)):
        folder = Path(spec)
        if not folder.is_dir():
            raise ExperimentError(
                f"scenarios must be a suite ({', '.join(scenarios.SUITES)}) or a folder of .npz files; "
                f"{str(folder)!r} is neither"
            )
        files = sorted(p for p in folder.glob("*.npz") if p.is_file())
        if not files:
            raise ExperimentError(f"no scenario .npz files in {str(folder)!r}")
        found = [(p.stem, str(p.resolve())) for p in files]
    else:
        found = []
        for item in spec:
            if not isinstance(item, str):
                raise InvalidTypeError(f"a scenario must be a name or a path, got {type(item).__name__}")
            named = _builtin_name(item)
            if named is not None:
                suite, i = named
                if i >= scenarios.COUNT:
                    raise ExperimentError(
                        f"scenario {item!r}: the {suite} suite has {scenarios.COUNT} walls (0..{scenarios.COUNT - 1})"
                    )
                found.append((f"{suite}-{i:02d}", f"{suite}:{i}"))
            else:
                found.append((Path(item).stem, str(Path(item).resolve())))
        if not found:
            raise ExperimentError("no scenarios given")
        names = [n for n, _ in found]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ExperimentError(f"scenario names must be unique, got {dup[0]!r} more than once")
    found = found[:count] if count is not None else found
    for _, source in found:  # every file is readable and valid before anything is written
        if source_suite(source) is None:
            try:
                Scene.load(source)
            except OSError as e:
                raise ExperimentError(f"cannot read scenario {source!r}: {e.strerror or e}") from None
            except PlastrError as e:
                raise ExperimentError(f"bad scenario {source!r}: {e}") from None
    return found


def parse_seeds(spec: Union[str, int, Iterable[int]]) -> List[int]:
    """Seeds from ``"0,1,2"``, a range ``"0-4"`` (both ends included), a mix of both,
    an int, or a list of ints; duplicates are dropped, order kept."""
    items: List[Any]
    if isinstance(spec, bool):
        raise InvalidTypeError("seeds must be ints or text such as '0,1,5-9', got bool")
    if isinstance(spec, int):
        items = [spec]
    elif isinstance(spec, str):
        items = []
        for part in (p.strip() for p in spec.split(",")):
            lo, dash, hi = part.partition("-")
            if not (lo.isdigit() and (not dash or hi.isdigit())):
                raise ExperimentError(f"seeds must look like '0,1,5-9', got {spec!r}")
            if dash and int(hi) - int(lo) >= MAX_SEEDS:
                raise ExperimentError(f"seeds {part!r}: at most {MAX_SEEDS} seeds")
            items.extend(range(int(lo), int(hi) + 1) if dash else [int(lo)])
    else:
        items = list(itertools.islice(spec, MAX_SEEDS + 1))
    seeds: List[int] = []
    seen = set()
    if len(items) > MAX_SEEDS:
        raise ExperimentError(f"at most {MAX_SEEDS} seeds, got {len(items)}")
    for s in items:
        if isinstance(s, bool) or not isinstance(s, int):
            raise InvalidTypeError(f"a seed must be an int, got {type(s).__name__}")
        if not 0 <= s < 2**64:
            raise ExperimentError(f"a seed must be in [0, 2**64), got {s}")
        if s not in seen:
            seen.add(s)
            seeds.append(s)
    if not seeds:
        raise ExperimentError(f"no seeds in {spec!r}")
    return seeds


def _check_settings(out: Path, settings: Settings, paper_loop_given: bool = True) -> Settings:
    """Writes ``settings`` into a new experiment folder, or checks that they are the
    held ones (all that decide results, compared as one; the version is not), and
    returns the settings to run under. A folder older than ``paper_loop`` ran every
    planner in its one loop: asked without a paper loop, it resumes as it ran."""
    path = out / SETTINGS
    if path.exists():
        try:
            doc = json.loads(path.read_text())
            held = Settings.from_json(doc)
        except (ValueError, ExperimentError) as e:
            raise ExperimentError(f"{path} is not a plastr experiment's settings file ({e})") from None
        older = isinstance(doc, dict) and "paper_loop" not in doc and held.world == "real"
        if older and not paper_loop_given and dataclasses.replace(held, paper_loop=settings.paper_loop) == settings:
            return held
        if held != settings:
            raise ExperimentError(
                f"{out} holds an experiment with {'; '.join(held.differences(settings))}; use another output folder"
            )
    else:
        atomic_write(path, (json.dumps(settings.to_json(), indent=1) + "\n").encode())
    return settings


class _Progress:
    """Episodes done and time left, on stderr: one redrawn line on a terminal, a line
    every 10 s otherwise."""

    def __init__(self, total: int, done: int, enabled: bool, unit: str = "episodes") -> None:
        self.total, self.done, self.start_done = total, done, done
        self.unit = unit
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.start = self.last = time.monotonic()
        self.show(force=True)

    def step(self) -> None:
        self.done += 1
        self.show(force=self.done == self.total)

    def show(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not (force or self.tty or now - self.last >= 10):
            return
        self.last = now
        ran, elapsed = self.done - self.start_done, now - self.start
        left = "?" if ran == 0 else _hms(elapsed / ran * (self.total - self.done))
        width = 30
        fill = width * self.done // max(self.total, 1)
        line = (
            f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} {self.unit}, "
            f"{_hms(elapsed)} elapsed, {left} left"
        )
        end = "\n" if not self.tty or self.done == self.total else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


#: PR_SET_PDEATHSIG of Linux's prctl(2): the signal a process gets when its parent dies
_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """A local worker's initializer: the worker ends when the process that started it
    dies, however it dies. A SIGKILL or the OOM killer runs no cleanup, and the pool's
    workers would run on, reparented to init, with multiprocessing's resource tracker
    (which ends with the last of them). On Linux the kernel kills the worker at once
    (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, even in the middle of a sweep); elsewhere, and
    as well, a thread watches the parent's pid. Resume is unchanged: an episode is in
    ``episodes.jsonl`` only once it is whole."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the watch below still ends the worker
            pass
    if os.getppid() != parent:  # the parent died before the signal was set
        os._exit(1)
    import threading

    threading.Thread(target=_watch_parent, args=(parent,), name="plastr-parent-watch", daemon=True).start()


def _watch_parent(parent: int, every: float = 0.5) -> None:
    while os.getppid() == parent:
        time.sleep(every)
    os._exit(1)


def _run_local(
    jobs: Sequence[Any], workers: int, run: Callable[[Any, int], Any] = run_job
) -> Generator[Any, None, None]:
    """``run(job, threads)`` of every job, in this process (``workers`` 1) or in
    ``workers`` processes, as they finish."""
    cores = os.cpu_count() or 1
    if workers == 1:
        for job in jobs:
            yield run(job, cores)
        return
    import concurrent.futures as cf
    import multiprocessing as mp

    # spawn, not fork: the parent may hold rayon threads, which a forked child would lack
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_die_with_parent, initargs=(os.getpid(),)
    )
    try:
        futures = [pool.submit(run, job, max(1, cores // workers)) for job in jobs]
        for f in cf.as_completed(futures):
            yield f.result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # what is finished is saved already
        raise
    pool.shutdown()


def _run_ray(
    jobs: Sequence[Any], address: Optional[str], run: Callable[[Any, int], Any] = run_job
) -> Generator[Any, None, None]:
    """As :func:`_run_local` on the Ray cluster at ``address``, one core a job."""
    try:
        import ray  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise ExperimentError("--executor ray needs Ray: pip install 'plastr[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    remote: Any = ray.remote(num_cpus=1)(run)
    pending = [remote.remote(job, 1) for job in jobs]
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        for ref in pending:
            ray.cancel(ref)


@dataclass
class Experiment:
    """A finished experiment: its folder, its jobs and their records in job order."""

    out: Path
    jobs: List[Job]
    records: List[Record]
    #: episodes this call ran (the others were already in the folder)
    ran: int
    seconds: float
    #: what decided the results, as ``experiment.json`` holds it
    settings: Settings = Settings()

    def table(self) -> str:
        from .report import table_markdown

        return table_markdown(self.records, [j.planner for j in self.jobs])


def run_experiment(
    out: PathLike,
    scenarios: Union[str, PathLike, Sequence[str]] = scenarios.DEFAULT_SUITE,
    count: Optional[int] = None,
    planners: Union[str, Sequence[str]] = DEFAULT_PLANNERS,
    actions: int = 20,
    seeds: Union[str, int, Iterable[int]] = (0,),
    workers: Optional[int] = None,
    executor: str = "local",
    address: Optional[str] = None,
    progress: bool = True,
    pictures: bool = True,
    world: str = "sim",
    on_record: Optional[Callable[[Record], None]] = None,
    model: Optional[Model] = None,
    loop: Optional[str] = None,
    settings: Optional[Settings] = None,
    world_spec: Optional[WorldSpec] = None,
    paper_loop: Optional[str] = None,
    end: str = "actions",
) -> Experiment:
    """Runs every (scenario, planner, seed) episode not yet in ``out`` and writes the
    results (see the module's description). Everything is checked before anything is
    written. ``workers`` local processes (default: one per core; 1 runs in this
    process), or ``executor="ray"`` on the Ray cluster at ``address`` (default: the
    one Ray finds, or a local one). ``world="real"`` runs each episode in the closed
    loop against the simulated real world (:mod:`plastr.real.closed_loop`) instead of in the
    planner's own simulator. ``model`` (a :class:`plastr.Model`, e.g. from
    :func:`plastr.real.calibration.load_model`): the planner's simulator runs under it (in
    the "sim" world the episodes' simulator too). ``loop``: the closed loop's parts in
    the "real" world, "plain" or some of "fusion+calibrate+stop+finish+buffer+camera" (:class:`plastr.Loop`;
    None: the default ``Loop()``'s) for the project's planner; ``paper_loop`` those of
    the planners made for the paper's loop, the baselines and PLASTR's presets (None:
    "plain", the paper's ``Loop.plain()``). ``world_spec``: the "real" world's
    :class:`plastr.real.world.WorldSpec` (None: the default vertical world). ``end``:
    "converged" ends each "real" episode where the paper's real protocol says its
    measured result converged (:mod:`plastr.experiments.protocol`; ``actions`` the
    cap), "actions" after all of them. ``settings``: those seven as one
    :class:`Settings` instead (then give none of them).
    ``on_record`` sees each newly finished record."""
    paper_loop_given = settings is not None or paper_loop is not None
    if settings is None:
        # checked
        settings = Settings(actions, world, model, loop, world_spec=world_spec, paper_loop=paper_loop, end=end)
    elif not isinstance(settings, Settings):
        raise InvalidTypeError(f"settings must be a plastr.experiments.driver.Settings, got {type(settings).__name__}")
    elif (actions, world, model, loop, world_spec, paper_loop, end) != (20, "sim", None, None, None, None, "actions"):
        raise ExperimentError("give the settings as settings= or as actions/world/model/loop/..., not both")
    names = planner_names(planners)
    if executor not in EXECUTORS:
        raise ExperimentError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    workers = worker_count(workers)
    seed_list = parse_seeds(seeds)
    found = resolve_scenarios(scenarios, count)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"output folder {str(out)!r} is a file")

    out.mkdir(parents=True, exist_ok=True)
    settings = _check_settings(out, settings, paper_loop_given)
    jobs = [Job(name, source, p, s, settings) for name, source in found for p in names for s in seed_list]
    held: Dict[Key, Record] = {}
    for rec in load_records(out):
        held.setdefault(rec.key, rec)
    suites = {source_suite(j.source) for j in jobs} | {source_suite(r.source) for r in held.values()}
    suites.discard(None)
    if len(suites) > 1:
        raise ExperimentError(
            f"{out} would mix the {' and '.join(sorted(str(s) for s in suites))} suites; "
            "run each suite in its own output folder"
        )
    for j in jobs:  # a held record must be this very episode, not a namesake
        old = held.get(j.key)
        if old is not None and (old.source != j.source or not old.ran_under(settings)):
            raise ExperimentError(
                f"{out} holds an episode {j.key} of {old.source!r} ({old.actions} actions, "
                f"{old.world!r} world, loop {old.loop!r}), not of {j.source!r} under these settings; "
                "use another output folder"
            )
    todo = [j for j in jobs if j.key not in held]
    bar = _Progress(len(jobs), len(jobs) - len(todo), progress)
    start = time.perf_counter()
    if todo:
        stream = _run_ray(todo, address) if executor == "ray" else _run_local(todo, min(workers, len(todo)))
        with contextlib.closing(stream), open(out / EPISODES, "ab") as log:
            for rec in stream:
                log.write((json.dumps(rec.to_json()) + "\n").encode())
                log.flush()
                os.fsync(log.fileno())
                held[rec.key] = rec
                bar.step()
                if on_record is not None:
                    on_record(rec)
    records = [held[j.key] for j in jobs]
    from . import report

    report.write_all(out, records, names, pictures=pictures)
    return Experiment(out, jobs, records, ran=len(todo), seconds=time.perf_counter() - start, settings=settings)
