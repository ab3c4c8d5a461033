"""snowcontact: vehicles riding over obstacles hidden under snow.

Reproduces and extends the ERDC report "Snow-Covered Obstacles' Effect on
Vehicle Mobility" (2020): rigid and deformable-snow quarter-car models, and MuJoCo quarter- and half-cars whose
ground contact is the report's snow law.
"""

from snowcontact.errors import ParameterError, SimulationDiverged
from snowcontact.mujoco_sim import HalfCarResult, simulate_mujoco
from snowcontact.params import VEHICLES, HalfCar, SnowCover, VehicleCorner, vehicle
from snowcontact.quarter_car import QuarterCarResult, simulate_quarter_car, state_space
from snowcontact.ride import CrossingMetrics, crossing_metrics
from snowcontact.scenario import Scenario, chirp_scenario, obstacle_scenario, road_scenario
from snowcontact.snow import RutField, RutMemory, WongSnowLaw, tire_contact
from snowcontact.terrain import (
    OBSTACLES,
    ChirpGround,
    CircularBump,
    FlatGround,
    iso_8608_road,
    wheel_following,
)

__all__ = [
    "OBSTACLES",
    "VEHICLES",
    "ChirpGround",
    "CircularBump",
    "CrossingMetrics",
    "FlatGround",
    "HalfCar",
    "HalfCarResult",
    "ParameterError",
    "QuarterCarResult",
    "RutField",
    "RutMemory",
    "Scenario",
    "SimulationDiverged",
    "SnowCover",
    "VehicleCorner",
    "WongSnowLaw",
    "chirp_scenario",
    "crossing_metrics",
    "iso_8608_road",
    "obstacle_scenario",
    "road_scenario",
    "simulate_mujoco",
    "simulate_quarter_car",
    "state_space",
    "tire_contact",
    "vehicle",
    "wheel_following",
]
