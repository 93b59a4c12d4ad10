"""The simulated real world and what plans in it: the world (:mod:`.world`, the
paper's Table I gap between the planner's simulator and a real wall), the project's
families of worlds (:mod:`.families`), the closed loop of measure, believe and plan
(:mod:`.closed_loop`), the calibration of a model from recorded sweeps
(:mod:`.calibration`), the recordings' files (:mod:`.recordings`) and the plaster no
sweep can make or unmake: what a region lacks, the operator's top-ups, the bucket
(:mod:`.material`).

Mirrors the Rust core's ``rust/real/``.
"""

from __future__ import annotations

from . import calibration, closed_loop, families, material, recordings, world
from .calibration import Fit, Row, TableI, accuracy
from .closed_loop import Belief, Loop, Prior, belief_scene, finishing, run_closed_loop
from .recordings import FitReport, Pair, load_model, load_pairs, load_recordings, save_model, save_pairs, save_recording
from .world import EFFECTS, KINECT_NFOV, SURFACES, World, WorldSpec

__all__ = [
    "calibration",
    "closed_loop",
    "families",
    "material",
    "recordings",
    "world",
    "World",
    "WorldSpec",
    "EFFECTS",
    "SURFACES",
    "KINECT_NFOV",
    "Loop",
    "Belief",
    "Prior",
    "run_closed_loop",
    "finishing",
    "belief_scene",
    "Row",
    "TableI",
    "Fit",
    "accuracy",
    "Pair",
    "FitReport",
    "save_pairs",
    "load_pairs",
    "save_recording",
    "load_recordings",
    "save_model",
    "load_model",
]
