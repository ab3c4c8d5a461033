"""The mobility limit in level snow: how deep may the snow be before a vehicle gets stuck?

For a vehicle, a snow density and a speed, ``mobility_limit`` drives a MuJoCo model with its default setup
(radial tyre, normal force, torque drive, plastic snow; or the point tyre, which alone feels the preset's ground
pressure: the radial tyre's footprint follows from its geometry) through level snow of growing depth, every
``scan_step_m``, then bisects between the deepest depth it crossed and the shallowest where it got stuck, to
``resolution_m``. It assumes that deeper snow never helps, as every resistance grows with the depth.

Each run that crosses gives the motion-resistance coefficient at its depth: the wheels' summed resistance (rolling,
compaction, bulldozing, the rut's and the belly's drag) over the weight the vehicle puts on its wheels on bare
ground, averaged over the steady part of the run. A run that gets stuck says what stopped it (``ride.stop_cause``:
the driveline, the belly or traction).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError, check_choice, check_finite, check_positive, check_workers
from snowcontact.models import MODELS
from snowcontact.params import MAX_SNOW_DEPTH_M
from snowcontact.snow import FINAL_DENSITY_READINGS
from snowcontact.tire import TIRE_MODELS

MIN_RESOLUTION_M = 1e-3
"""Finest depth resolution a search takes, m: a millimetre, far below what the snow's depth is known to."""
MOBILITY_RUN_UP_M = 1.0
"""Level snow before the steady part of a mobility run begins, m."""
MOBILITY_RUN_M = 7.0
"""Length of a mobility run, m: the vehicle must get through it to have crossed (about three wheelbases)."""
STEADY_FROM_M = 2.0
"""Where the steady part of a mobility run begins, m: its static start's settling is over by then."""
HOLD_TOLERANCE = 0.005
"""A run that gets through still loses its speed when it ends more than this share of the set speed below it and
that shortfall grew by more than this share over its last metre: its drive is at a limit below the snow's
resistance and it would stop further on (in 0.25 g/cm^3 snow the HMMWV ends 1.1 m at 0.70 of its 8 km/h, losing
0.12 m/s^2). One that ends near its speed (the driver's overshoot after a dip) or regaining it holds it
(assumption: the driver holds the set speed to a fraction of a per cent with drive in hand)."""


@dataclass(frozen=True)
class MobilityRun:
    """One run through level snow.

    Attributes:
        depth_m: the snow's depth, m.
        crossed: the vehicle got through ``MOBILITY_RUN_M`` not still losing its speed (``HOLD_TOLERANCE``).
        resistance_coefficient: the wheels' mean motion resistance over its weight on them (None if stuck).
        stopped_by: ``driveline``, ``belly`` or ``traction`` when stuck; ``""`` when it crossed.
        belly_share: the belly's share of the weight the snow and tyres carry, at the end of the run.
    """

    depth_m: float
    crossed: bool
    resistance_coefficient: float | None
    stopped_by: str
    belly_share: float


@dataclass(frozen=True)
class MobilityLimit:
    """The deepest level snow a vehicle crosses at a speed.

    Attributes:
        vehicle, density_gcc, speed_kmh, model, tire_model, final_density: the case.
        deepest_crossed_m: the deepest snow it crossed, m (0 if it crossed none scanned).
        stuck_depth_m: the shallowest where it got stuck, m; None if it crossed every depth scanned.
        stopped_by: what stopped it there (``MobilityRun.stopped_by``); ``""`` if nothing did.
        runs: every run, by depth.
    """

    vehicle: str
    density_gcc: float
    speed_kmh: float
    model: str
    tire_model: str
    final_density: str
    deepest_crossed_m: float
    stuck_depth_m: float | None
    stopped_by: str
    runs: tuple[MobilityRun, ...]

    def rows(self) -> list[dict]:
        """One table row per run: the case, the run and the limit."""
        case = {
            "vehicle": self.vehicle,
            "model": self.model,
            "tire_model": self.tire_model,
            "final_density": self.final_density,
            "snow_density_gcc": self.density_gcc,
            "speed_kmh": self.speed_kmh,
            "deepest_crossed_m": self.deepest_crossed_m,
            "stuck_depth_m": self.stuck_depth_m,
            "limited_by": self.stopped_by or "none",
        }
        return [
            {
                **case,
                "snow_depth_m": run.depth_m,
                "crossed": run.crossed,
                "resistance_coefficient": run.resistance_coefficient,
                "stopped_by": run.stopped_by or "none",
                "belly_share": run.belly_share,
            }
            for run in sorted(self.runs, key=lambda run: run.depth_m)
        ]


@dataclass(frozen=True)
class MobilitySearch:
    """How ``mobility_limit`` searches: the speed to hold, the depths to try and the vehicle model.

    Attributes:
        speed_kmh: the speed the vehicle must hold, km/h.
        max_depth_m: the deepest snow tried, m.
        scan_step_m: the depth step of the scan, m.
        resolution_m: the bisection's resolution, m.
        model: a MuJoCo vehicle model (``MODELS``).
        tire_model: ``radial`` or ``point`` (``VehicleSetup.tire_model``; normal force, torque drive).
        final_density: the snow's final density reading (``SnowCover.final_density``).
    """

    speed_kmh: float = 8.0
    max_depth_m: float = 2.0
    scan_step_m: float = 0.2
    resolution_m: float = 0.05
    model: str = "half-mujoco"
    tire_model: str = "radial"
    final_density: str = "crrel"

    def __post_init__(self) -> None:
        check_choice("model", self.model, tuple(name for name, model in MODELS.items() if model.multibody))
        check_choice("tire_model", self.tire_model, TIRE_MODELS)
        check_choice("final_density", self.final_density, FINAL_DENSITY_READINGS)
        check_positive("speed_kmh", self.speed_kmh)
        check_positive("max_depth_m", self.max_depth_m)
        if self.max_depth_m > MAX_SNOW_DEPTH_M:
            raise ParameterError("max_depth_m", self.max_depth_m, f"a depth of at most {MAX_SNOW_DEPTH_M:g} m")
        if not MIN_RESOLUTION_M <= check_finite("scan_step_m", self.scan_step_m) <= self.max_depth_m:
            raise ParameterError(
                "scan_step_m",
                self.scan_step_m,
                f"a step from {MIN_RESOLUTION_M:g} m to --max-depth-m ({self.max_depth_m:g} m)",
            )
        if not MIN_RESOLUTION_M <= check_finite("resolution_m", self.resolution_m) <= self.scan_step_m:
            raise ParameterError(
                "resolution_m",
                self.resolution_m,
                f"a resolution from {MIN_RESOLUTION_M:g} m to --scan-step-m ({self.scan_step_m:g} m)",
            )

    def check(self, vehicles: Sequence[str], densities_gcc: Sequence[float]) -> None:
        """Refuse, before any run, a case that cannot run: each vehicle and density resolved at the deepest snow
        searched (what ``resolve_run`` refuses names ``speed_kmh`` for a run too long for the memory budget)."""
        from snowcontact.runs import resolve_run

        if isinstance(vehicles, str) or not isinstance(vehicles, Sequence):  # "hmmwv" would be five vehicles
            raise ParameterError("vehicles", vehicles, "a sequence of vehicle names, e.g. ['hmmwv']")
        if not isinstance(densities_gcc, Sequence | np.ndarray):
            raise ParameterError("densities_gcc", densities_gcc, "a sequence of densities, g/cm^3, e.g. [0.25]")
        for vehicle_name in vehicles:
            for density_gcc in densities_gcc:
                scenario = mobility_scenario(
                    vehicle_name, density_gcc, self.max_depth_m, self.speed_kmh, self.final_density
                )
                try:
                    resolve_run(scenario, self.model, setup=self.setup)
                except ParameterError as error:
                    if error.name == "dt_s":
                        raise ParameterError("speed_kmh", self.speed_kmh, "a speed whose run fits in memory") from None
                    raise

    @property
    def setup(self):
        """The vehicle setup of its runs: ``tire_model``, normal force, torque drive."""
        from snowcontact.tire import VehicleSetup

        return VehicleSetup(tire_model=self.tire_model)


def mobility_scenario(
    vehicle_name: str, density_gcc: float, depth_m: float, speed_kmh: float, final_density: str = "crrel"
):
    """The level-snow run of a mobility search at one depth."""
    from snowcontact.scenario import obstacle_scenario
    from snowcontact.snow import SnowCover
    from snowcontact.vehicles import vehicle

    return obstacle_scenario(
        vehicle(vehicle_name),
        "flat",
        speed_kmh,
        snow=SnowCover(depth_m, density_gcc, final_density),
        run_up_m=MOBILITY_RUN_UP_M,
        run_out_m=MOBILITY_RUN_M - MOBILITY_RUN_UP_M,
    )


def mobility_result(vehicle_name: str, density_gcc: float, depth_m: float, search: MobilitySearch = MobilitySearch()):
    """The ``Result`` of the search's model and setup (``MobilitySearch.setup``) driven through ``depth_m`` of level
    snow at its speed."""
    from snowcontact.runs import simulate

    scenario = mobility_scenario(vehicle_name, density_gcc, depth_m, search.speed_kmh, search.final_density)
    return simulate(scenario, search.model, setup=search.setup)


def mobility_run(
    vehicle_name: str, density_gcc: float, depth_m: float, search: MobilitySearch = MobilitySearch()
) -> MobilityRun:
    """Drive the search's model through ``depth_m`` of level snow (``mobility_result``), and rate the run."""
    from snowcontact.models import model_named
    from snowcontact.ride import stop_cause

    result = mobility_result(vehicle_name, density_gcc, depth_m, search)
    wheels = list(result.wheels.values())
    tyres_n = sum(float(wheel["vertical_force_n"][-1]) for wheel in wheels)
    belly_n = float(result.body["belly_load_n"][-1])
    belly_share = belly_n / (belly_n + tyres_n) if belly_n + tyres_n > 0 else 0.0
    if not result.crossed or not holds_speed(result):
        return MobilityRun(depth_m, False, None, stop_cause(result), belly_share)
    weight_n = sum(c.static_load_n for c in model_named(search.model).corners(result.scenario.corner))
    resistance_n = sum(wheel["motion_resistance_n"][result.x_m > STEADY_FROM_M] for wheel in wheels)
    return MobilityRun(depth_m, True, float(np.mean(resistance_n)) / weight_n, "", belly_share)


def holds_speed(result) -> bool:
    """Whether a run that got through is not still losing its set speed at its end (``HOLD_TOLERANCE``)."""
    speed_mps, set_mps = result.body["speed_mps"], result.scenario.speed_mps
    metre_before_index = int(np.flatnonzero(result.x_m >= result.x_m[-1] - 1.0)[0])  # it may have rolled back
    short_mps, short_before_mps = set_mps - speed_mps[-1], set_mps - speed_mps[metre_before_index]
    tolerance_mps = HOLD_TOLERANCE * set_mps
    return not (short_mps > tolerance_mps and short_mps - short_before_mps > tolerance_mps)


def mobility_limit(
    vehicle_name: str,
    density_gcc: float,
    search: MobilitySearch = MobilitySearch(),
    run: Callable[..., MobilityRun] = mobility_run,
) -> MobilityLimit:
    """Scan, then bisect, for the deepest level snow crossed (module docstring); ``run`` rates one depth."""
    runs: list[MobilityRun] = []

    def attempt(depth_m: float) -> MobilityRun:
        runs.append(run(vehicle_name, density_gcc, round(depth_m, 6), search))
        return runs[-1]

    crossed_m, stuck = 0.0, None
    for k in range(1, math.floor(search.max_depth_m / search.scan_step_m + 1e-9) + 1):
        outcome = attempt(k * search.scan_step_m)
        if not outcome.crossed:
            stuck = outcome
            break
        crossed_m = outcome.depth_m
    while stuck is not None and stuck.depth_m - crossed_m > search.resolution_m * (1 + 1e-9):
        middle_m = round((crossed_m + stuck.depth_m) / 2, 6)
        if middle_m in (crossed_m, stuck.depth_m):  # the depths' rounding is reached: nothing new to try
            break
        outcome = attempt(middle_m)
        if outcome.crossed:
            crossed_m = outcome.depth_m
        else:
            stuck = outcome
    return MobilityLimit(
        vehicle_name,
        density_gcc,
        search.speed_kmh,
        search.model,
        search.tire_model,
        search.final_density,
        crossed_m,
        None if stuck is None else stuck.depth_m,
        "" if stuck is None else stuck.stopped_by,
        tuple(runs),
    )


def _limit_of(case: tuple) -> MobilityLimit:
    return mobility_limit(*case)


def mobility_limits(
    vehicles: Sequence[str],
    densities_gcc: Sequence[float],
    search: MobilitySearch = MobilitySearch(),
    workers: int = 1,
    progress=None,
) -> list[MobilityLimit]:
    """``mobility_limit`` of every vehicle at every density, on ``workers`` processes; ``progress(done, total)``.
    Every case is checked first (``MobilitySearch.check``)."""
    check_workers(workers)
    search.check(vehicles, densities_gcc)
    cases = [(vehicle, density, search) for vehicle in vehicles for density in densities_gcc]
    if progress is not None:
        progress(0, len(cases))
    if workers <= 1 or len(cases) == 1:
        limits = []
        for case in cases:
            limits.append(_limit_of(case))
            if progress is not None:
                progress(len(limits), len(cases))
        return limits
    import multiprocessing

    from snowcontact.sweep import worker_start

    # Interrupts are this process's to handle (Ctrl-C, SIGTERM): it stops the workers, which ignore them, at once,
    # their searches unfinished.
    pool = multiprocessing.Pool(min(workers, len(cases)), initializer=worker_start)
    limits = []
    try:
        for limit in pool.imap(_limit_of, cases):
            limits.append(limit)
            if progress is not None:
                progress(len(limits), len(cases))
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.close()
        pool.join()
    return limits


def plot_mobility(limits: Sequence[MobilityLimit], path) -> None:
    """The resistance coefficient by depth of every case, up to its limit (dotted where it got stuck): a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from snowcontact.studies import save_figure

    figure, axes = plt.subplots(figsize=(7.5, 4.5))
    for limit in limits:
        crossed = sorted((run.depth_m, run.resistance_coefficient) for run in limit.runs if run.crossed)
        depths_m = [depth for depth, _ in crossed]
        coefficients = [coefficient for _, coefficient in crossed]
        label = f"{limit.vehicle} {limit.tire_model} tyre, {limit.density_gcc:g} g/cm^3"
        if limit.final_density != MobilitySearch.final_density:
            label += f" ({limit.final_density})"
        (line,) = axes.plot(depths_m, coefficients, marker="o", label=label)
        if limit.stuck_depth_m is not None:
            axes.axvline(limit.stuck_depth_m, color=line.get_color(), linestyle=":", linewidth=1)
    axes.set_xlabel("level snow depth, m")
    axes.set_ylabel("motion resistance / weight")
    axes.set_title(f"Motion resistance in level snow at {limits[0].speed_kmh:g} km/h (dotted: stuck)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    save_figure(figure, Path(path))
