"""Where a run leaves what the model stands for: one warning line each, the run still completes.

Sources: [R] the report (section 2: test speeds; section 5: the ground pressures
it applies the snow law at), [C] Richmond, CRREL Report 95-7 (the shallow-snow
tests the law descends from), as [N] section 3 in ``params`` states them.
"""

from __future__ import annotations

import numpy as np

from snowcontact.models import MODELS
from snowcontact.ride import CrossingMetrics, RunTally
from snowcontact.terrain import ChirpGround
from snowcontact.tire import radial_footprint_pressure_pa

TESTED_SPEEDS_KMH = (8.0, 16.0)
"""[R] section 2: the HMMWV crossed bumps 1-2 at 8 km/h and bump 3 at 16 km/h."""
TESTED_SNOW_DEPTH_M = (0.10, 0.37)
"""[C]: snow depths of the tests."""
TESTED_SNOW_DENSITY_GCC = (0.11, 0.25)
"""[C]: initial snow densities of the tests."""
REPORT_GROUND_PRESSURE_KPA = (13.8, 55.0)
"""[R]: the static ground pressures the report applies its snow law at (the regression's own range is not given)."""
FOOTPRINT_PRESSURE_FACTOR = 2.0
"""A radial tyre whose footprint pressure (``tire.radial_footprint_pressure_pa``) is more than this factor from the
vehicle's stated ground pressure does not stand for that vehicle's ground pressure (assumption: the HMMWV's 55 kPa
against its radial tyre's 75 kPa is a reading of one vehicle; the low-ground-pressure preset's 13.8 kPa, 5.4 times
less with the same tyre, is not)."""


def validity_warnings(run: RunTally, metrics: CrossingMetrics) -> list[str]:
    """One sentence per way this run (its ``RunTally``) leaves the model's validity (empty when it stays inside)."""
    scenario = run.scenario
    snow, corner = scenario.snow, scenario.corner
    found = []
    if run.first_pull_s is not None:
        found.append(
            f"the tyre pulled on the ground (normal force down to {metrics.min_normal_force_n:.0f} N, first at "
            f"t = {run.first_pull_s:.3f} s{_chirp_note(scenario.ground, run.first_pull_s)}): a real tyre "
            "cannot, the report's bilateral linear tyre is outside its validity here (--tire-contact unilateral)"
        )
    elif run.first_lift_off_s is not None:
        tyre = "radial" if run.setup is not None and run.setup.tire_model == "radial" else "linear point"
        found.append(
            f"the wheel left the ground at t = {run.first_lift_off_s:.3f} s"
            f"{_chirp_note(scenario.ground, run.first_lift_off_s)}: the {tyre} tyre models contact, not the "
            "landing impact, so forces and accelerations after it are indicative"
        )
    if metrics.high_centred:
        found.append(
            f"high-centred: the belly reaches the snow or the obstacle (clearance down to "
            f"{metrics.min_belly_clearance_m:.3f} m); "
            + (
                "the snow's support of it (Wong pressure over its area) and its drag (compaction, and bulldozing "
                "beyond z_w) are modelled"
                if run.driven
                else "belly drag is not modelled at constant speed, the vehicle may be stuck (--drive torque)"
            )
        )
    if run.setup is not None and run.setup.tire_model == "radial" and metrics.max_sinkage_m > corner.tire_radius_m:
        found.append(
            f"the tyres sank {metrics.max_sinkage_m:.2f} m, deeper than their radius {corner.tire_radius_m:g} m: the "
            "radial tyre's lower half presses the snow down (Bekker's compaction work), the snow above its centre "
            "is bulldozed (Wong's passive-pressure formulation, not calibrated on snow)"
        )
    footprint = None if run.setup is None else footprint_pressure_warning(corner, run.setup)
    if footprint is not None:
        found.append(footprint)
    cover = None if snow.is_bare else _cover_range(scenario, run.model)
    if cover is not None:
        depths, densities = cover
        if depths[1] > corner.ground_clearance_m:
            found.append(
                f"snow depth {depths[1]:g} m is deeper than the ground clearance {corner.ground_clearance_m:g} m: "
                "the belly clears the snow between the tracks only while the tyres sink less than the clearance "
                f"(it kept {metrics.min_belly_clearance_m:.3f} m here)"
            )
        model = MODELS[run.model]  # its ruts' trailing resistance: plastic snow, wheels behind others on a track
        trailing = snow.memory == "plastic" and len(model.corners(corner)) > len(model.tracks)
        found += cover_warnings(corner, depths, densities, trailing)
    if run.duration_s < corner.bounce_period_s:
        found.append(
            f"the run lasts {run.duration_s:.2f} s, less than one period of the body's bounce "
            f"({corner.bounce_period_s:.2f} s): its ride measures may miss the body's response to the terrain "
            "(a longer survey, or --run-out-m past an obstacle)"
        )
    if scenario.speed_kmh > TESTED_SPEEDS_KMH[1]:
        found.append(
            f"speed {scenario.speed_kmh:g} km/h is above the report's test speeds "
            f"({TESTED_SPEEDS_KMH[0]:g} and {TESTED_SPEEDS_KMH[1]:g} km/h)"
        )
    return found


def cover_warnings(
    corner, depths_m: tuple[float, float], densities_gcc: tuple[float, float], trailing_wheels: bool
) -> list[str]:
    """Where a snow cover of these (least, most) depths and densities leaves what the CRREL law was fitted on, and
    the vehicle's ground pressure what the report applies it at (``trailing_wheels``: wheels run in the ruts of
    wheels ahead on their track, whose [C] eq. 8 resistance grows with the depth)."""
    found = []
    low, high = TESTED_SNOW_DEPTH_M
    if depths_m[0] < low or depths_m[1] > high:
        trailing = (
            "; the trailing wheels' resistance, [C] eq. 8 in proportion to the depth, is extrapolated with it"
            if trailing_wheels and depths_m[1] > high
            else ""
        )
        found.append(
            f"snow depth {span(depths_m, 'm')} is outside the {low * 100:g}-{high * 100:g} cm the CRREL "
            f"shallow-snow law was tested on (Richmond, CRREL 95-7){trailing}"
        )
    low, high = TESTED_SNOW_DENSITY_GCC
    if densities_gcc[0] < low or densities_gcc[1] > high:
        found.append(
            f"snow density {span(densities_gcc, 'g/cm^3')} is outside the {low:g}-{high:g} g/cm^3 the CRREL "
            "shallow-snow law was tested on (Richmond, CRREL 95-7)"
        )
    low, high = REPORT_GROUND_PRESSURE_KPA
    pressure_kpa = corner.static_ground_pressure_pa / 1e3
    if not low <= round(pressure_kpa, 6) <= high:
        found.append(
            f"static ground pressure {pressure_kpa:.4g} kPa is outside the {low:g}-{high:g} kPa the report "
            "applies its snow law at"
        )
    return found


def footprint_pressure_warning(corner, setup) -> str | None:
    """The warning for a radial tyre that does not stand for the vehicle's stated ground pressure
    (``FOOTPRINT_PRESSURE_FACTOR``), None where it does or the tyre is the point tyre."""
    if setup.tire_model != "radial" or setup.ray_count == 1:
        return None
    footprint_kpa = radial_footprint_pressure_pa(corner, setup) / 1e3
    stated_kpa = corner.static_ground_pressure_pa / 1e3
    if max(footprint_kpa / stated_kpa, stated_kpa / footprint_kpa) <= FOOTPRINT_PRESSURE_FACTOR:
        return None
    return (
        f"the radial tyre does not feel the vehicle's static ground pressure {stated_kpa:.3g} kPa: its footprint "
        f"follows from its radius, width and stiffness ({footprint_kpa:.3g} kPa on rigid ground); --tire-model "
        "point applies the stated pressure"
    )


def _cover_range(scenario, model: str) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """(least, most) virgin snow depth where there is snow, and initial density, over the run: of a survey, over
    the lines the model's wheel tracks run on (None where they meet no snow)."""
    surveyed = scenario.surveyed_cover(MODELS[model].tracks)
    if surveyed is not None:
        depth, density = surveyed
        snowy = depth > 0.0
        if not np.any(snowy):
            return None
        return (float(depth[snowy].min()), float(depth[snowy].max())), (float(density.min()), float(density.max()))
    snow = scenario.snow
    return (snow.depth_m, snow.depth_m), (snow.density_gcc, snow.density_gcc)


def span(values: tuple[float, float], unit: str) -> str:
    """``0.1-0.3 m``, or ``0.2 m`` when both ends agree."""
    low, high = values
    return f"{low:g} {unit}" if low == high else f"{low:g}-{high:g} {unit}"


def _chirp_note(ground, time_s: float) -> str:
    if not isinstance(ground, ChirpGround):
        return ""
    return f", the chirp at {ground.frequency_hz(time_s):.2f} Hz"
