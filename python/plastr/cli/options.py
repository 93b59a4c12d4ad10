"""What several commands share: the parser class, whole-number arguments, the
simulated real world's options, ``--model`` and ``--view``."""

from __future__ import annotations

import argparse
from typing import Any, NoReturn, Optional

from ..errors import ExperimentError

__all__ = ["Parser", "positive", "world_spec", "load_model", "view_option", "view_target", "WORLD_MODEL", "LIVE"]

#: ``--model world``: the world's own model (WorldSpec.model); ``closest``, its name
#: when it was an approximation (0.3.0 and before), still reads as it
WORLD_MODEL = "world"
_WORLD_MODEL_NAMES = (WORLD_MODEL, "closest")


#: ``--view`` without a file: a Rerun viewer spawned
LIVE = "live"


class Parser(argparse.ArgumentParser):
    """Bad arguments give one line, not the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def view_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--view [FILE.rrd]``: ``what`` in Rerun's 3-D view (plastr.robot.view)."""
    p.add_argument(
        "--view",
        nargs="?",
        const=LIVE,
        default=None,
        metavar="FILE.rrd",
        type=_rrd,
        help=f"{what} in Rerun's 3-D view: a viewer spawned, or saved as FILE.rrd (needs plastr[view])",
    )


def _rrd(text: str) -> str:
    from ..errors import InvalidValueError
    from ..robot.view import rrd_path

    try:
        return rrd_path(text)
    except InvalidValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def view_target(view: Optional[str]) -> Optional[str]:
    """``--view``'s value as :class:`plastr.robot.view.View`'s target: None for a viewer."""
    return None if view == LIVE else view


def load_model(path: Optional[str], spec: Any = None, sources: Any = ()) -> Any:
    if path is None:
        return None
    if path in _WORLD_MODEL_NAMES:
        return _world_model(spec, sources)
    from ..real.recordings import load_model as load

    return load(path)


def _world_model(spec: Any, sources: Any) -> Any:
    """``spec``'s world's own model on the scenes of ``sources``: one model per
    experiment, so their trowels must agree (the model's b is the world trowel's)."""
    from ..experiments.records import load_scene

    if spec is None:
        raise ExperimentError(f"--model {WORLD_MODEL} is the real world's own model: give --world real")
    models = {spec.model(load_scene(source)) for _, source in sources}
    if len(models) != 1:
        raise ExperimentError(f"--model {WORLD_MODEL} needs scenarios with one trowel (its b is the world trowel's)")
    return models.pop()


def world_spec(args: argparse.Namespace) -> Any:
    """The world of ``--surface``, ``--world-spec`` and ``--world-family`` (None in the
    "sim" world); one of the three at most."""
    from ..real import families
    from ..real.world import WorldSpec

    options = (("--surface", args.surface), ("--world-spec", args.world_spec), ("--world-family", args.world_family))
    given = [o for o, v in options if v is not None]
    if args.world != "real":
        if given:
            raise ExperimentError(f"{given[0]} sets the simulated real world: give --world real")
        return None
    if len(given) > 1:
        raise ExperimentError(f"give {' or '.join(given)}, not both (a world spec names its surface)")
    if args.world_family is not None:
        return families.family(args.world_family)
    if args.world_spec is not None:
        return WorldSpec.load(args.world_spec)
    return WorldSpec(args.surface or "vertical")
