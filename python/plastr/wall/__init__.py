"""A wall beyond one reach: the stations that cover it (:mod:`.stations`), trowelling
it station by station in simulation (:mod:`.by_station`, 0.1.0's ``plastr.wall``), the
same on a robot (:mod:`.on_robot`) and studies of many walls (:mod:`.building`).

Mirrors the Rust core's ``rust/wall/``.
"""

from __future__ import annotations

from . import building, by_station, on_robot, stations
from .building import Building, WallJob, run_building
from .by_station import (
    ACTIONS_PER_M2,
    MAX_VISITS,
    Region,
    TimeModel,
    Visit,
    WallLedger,
    WallRun,
    regions,
    station_plan,
    station_regions,
    trowel_wall,
)
from .on_robot import trowel_wall_on_robot
from .stations import (
    Base,
    BaseDriver,
    ManualBase,
    Placement,
    Reach,
    Registration,
    SimulatedBase,
    Station,
    StationPlan,
    plan_stations,
    reach,
    register_station,
)

__all__ = [
    "building",
    "by_station",
    "on_robot",
    "stations",
    "Base",
    "Reach",
    "reach",
    "Station",
    "StationPlan",
    "plan_stations",
    "Placement",
    "BaseDriver",
    "SimulatedBase",
    "ManualBase",
    "Registration",
    "register_station",
    "ACTIONS_PER_M2",
    "MAX_VISITS",
    "TimeModel",
    "Region",
    "regions",
    "station_regions",
    "WallLedger",
    "Visit",
    "WallRun",
    "station_plan",
    "trowel_wall",
    "trowel_wall_on_robot",
    "WallJob",
    "Building",
    "run_building",
]
