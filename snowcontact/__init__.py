"""snowcontact: vehicles riding over obstacles hidden under snow.

Reproduces and extends the ERDC report "Snow-Covered Obstacles' Effect on Vehicle Mobility" (2020): rigid
and deformable-snow quarter-car models, and MuJoCo quarter-cars, half-cars and full cars whose ground contact
is the report's snow law (the table of models: ``MODELS``). ``simulate(scenario, model=...)`` runs any of them
and returns a ``Result`` of one shape; ``simulate_blocks`` gives the same run block by block, for routes of
any length in constant memory (rate them with ``RunTally``, write them with ``output.ColumnWriter``);
``resolve_run`` checks a run once, before anything runs; ``mobility_limits`` finds the deepest level snow a
vehicle crosses.
"""

from snowcontact.errors import ParameterError, SimulationDiverged
from snowcontact.mobility import MobilityLimit, MobilitySearch, mobility_limit, mobility_limits
from snowcontact.models import MODELS, Model
from snowcontact.quarter_car import state_space
from snowcontact.result import Result, SnowFieldFrames
from snowcontact.ride import CrossingMetrics, RunTally, crossing_metrics
from snowcontact.run_spec import RunSpec
from snowcontact.runs import ResolvedRun, resolve_run, simulate, simulate_blocks, simulate_passes
from snowcontact.scenario import Scenario, chirp_scenario, obstacle_scenario, road_scenario
from snowcontact.snow import RutMemory, SnowCover, SnowField, WongSnowLaw, contact_law
from snowcontact.terrain import (
    OBSTACLES,
    ChirpGround,
    CircularBump,
    FlatGround,
    iso_8608_road,
    wheel_following,
)
from snowcontact.tire import VehicleSetup
from snowcontact.vehicles import VEHICLES, FullCar, HalfCar, VehicleCorner, vehicle


def plugin_path() -> str:
    """The snow contact's MuJoCo engine plugin, built with the package: after
    ``mujoco.mj_loadPluginLibrary(snowcontact.plugin_path())`` any MuJoCo program compiles scenes that declare
    ``<plugin plugin="snowcontact.wong">`` instances (``multibody.plugin``)."""
    from snowcontact.multibody.plugin import plugin_path as built

    return built()


__all__ = [
    "MODELS",
    "OBSTACLES",
    "VEHICLES",
    "ChirpGround",
    "CircularBump",
    "CrossingMetrics",
    "FlatGround",
    "FullCar",
    "HalfCar",
    "MobilityLimit",
    "MobilitySearch",
    "Model",
    "ParameterError",
    "ResolvedRun",
    "Result",
    "RunSpec",
    "RunTally",
    "RutMemory",
    "Scenario",
    "SimulationDiverged",
    "SnowCover",
    "SnowField",
    "SnowFieldFrames",
    "VehicleCorner",
    "VehicleSetup",
    "WongSnowLaw",
    "chirp_scenario",
    "contact_law",
    "crossing_metrics",
    "iso_8608_road",
    "mobility_limit",
    "mobility_limits",
    "obstacle_scenario",
    "plugin_path",
    "resolve_run",
    "road_scenario",
    "simulate",
    "simulate_blocks",
    "simulate_passes",
    "state_space",
    "vehicle",
    "wheel_following",
]
