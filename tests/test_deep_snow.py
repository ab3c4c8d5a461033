"""Deep level snow: a buried radial tyre pushes back what it compacts, the wheels behind meet the resistance field
data find in a rut (CRREL 95-7, eq. 8), and the default HMMWV gets stuck where the snow carries its belly."""

import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.params import ROLLING_RESISTANCE_COEFFICIENT, TRAILING_DEPTH_SCALE_M, snow_strength_pa
from snowcontact.snow import compaction_resistance_n

HMMWV = vehicle("hmmwv")


def _level(depth_m: float, run_out_m: float = 3.0):
    return obstacle_scenario(HMMWV, "flat", snow=SnowCover(depth_m, 0.25), run_up_m=1.0, run_out_m=run_out_m)


def _steady(result, wheel: str, name: str) -> np.ndarray:
    return result.wheels[wheel][name][result.x_m > 2.0]


@pytest.mark.parametrize("depth_m", [0.6, 1.0])
def test_a_buried_radial_tyre_pushes_back_the_compaction_work(depth_m):
    """Rolling at constant speed, the rays' resultant along the track is the work of compacting the snow per metre,
    Bekker's b P_w z_w (1 - u + u ln u), u = 1 - d / z_w, at the tyre's sinkage d, also once the snow's surface lies
    above the wheel centre (1.0 m of 0.25 g/cm^3 snow: z_w = 0.5 m, the tyre's radius 0.47 m): b P_w z_w = 0.33 m x
    12.09 kPa x 0.5 m = 1.99 kN there. (A ray's column taken where the ray meets the virgin surface put a buried
    tyre's rear rays on the virgin snow ahead of it: they pushed it forward.)"""
    run = simulate(_level(depth_m), "quarter-mujoco", setup=VehicleSetup("radial", "normal", "constant-speed"))
    (wheel,) = run.wheels
    sinkage_m = float(np.mean(_steady(run, wheel, "sinkage_m")))
    max_sinkage_m, strength_pa = depth_m * (1 - 0.25 / 0.5), snow_strength_pa(0.25)
    u = 1.0 - sinkage_m / max_sinkage_m
    bekker_n = 0.33 * strength_pa * max_sinkage_m * (1.0 - u + u * np.log(u) if u > 0 else 1.0)
    pushed_back_n = -float(np.mean(_steady(run, wheel, "longitudinal_force_n")))
    assert pushed_back_n == pytest.approx(bekker_n, rel=0.03)


@pytest.mark.parametrize("depth_m", [0.145, 0.44])
def test_the_rear_wheel_in_the_front_wheels_rut_meets_crrel_trailing_resistance(depth_m):
    """The rear wheel runs in the rut the front wheel left and compacts nothing more (it is lighter); CRREL 95-7's
    eq. 8 gives it 0.0475 of its load times the depth ratio, h / 0.22 m above 0.22 m (2 at 0.44 m), 1 below, on top
    of its rolling resistance. The front wheel meets none of it. (The report's point tyre: its sinkage follows its
    load alone, so the lighter rear wheel sinks exactly no deeper than the rut.)"""
    run = simulate(_level(depth_m), "half-mujoco", setup=VehicleSetup.as_in_report())
    ratio = max(depth_m / TRAILING_DEPTH_SCALE_M, 1.0)
    rolling_n = ROLLING_RESISTANCE_COEFFICIENT * _steady(run, "rear", "normal_force_n")
    expected_n = rolling_n + 0.0475 * ratio * _steady(run, "rear", "vertical_force_n")
    np.testing.assert_allclose(_steady(run, "rear", "motion_resistance_n"), expected_n, rtol=1e-9)
    # The front wheel: rolling and Bekker's compaction of the virgin snow, nothing more.
    max_sinkage_m = depth_m * (1 - 0.25 / 0.5)
    sinkage_m = _steady(run, "front", "sinkage_m")
    compaction_n = compaction_resistance_n(0.33, sinkage_m, 0.0, max_sinkage_m, snow_strength_pa(0.25))
    expected_n = ROLLING_RESISTANCE_COEFFICIENT * _steady(run, "front", "normal_force_n") + compaction_n
    np.testing.assert_allclose(_steady(run, "front", "motion_resistance_n"), expected_n, rtol=1e-9)


def test_the_default_hmmwv_gets_stuck_where_the_snow_carries_its_belly():
    """Defaults (radial tyre, torque drive, plastic snow): in 1.5 m of 0.25 g/cm^3 level snow the tyres sink until
    the belly rests on the snow, which carries most of the weight; the unloaded wheels' traction no longer meets
    their compaction, the rear's rut resistance and the belly's drag, and the half-car stops. In 0.6 m it crosses."""
    deep = simulate(_level(1.5, run_out_m=8.0), "half-mujoco")
    assert not deep.crossed and deep.stopped_at_m is not None
    tyres_n = sum(wheel["vertical_force_n"][-1] for wheel in deep.wheels.values())
    assert deep.body["belly_load_n"][-1] > tyres_n
    shallow = simulate(_level(0.6, run_out_m=4.0), "half-mujoco")
    assert shallow.crossed and np.max(shallow.body["belly_load_n"]) == 0.0


def test_a_planner_is_told_what_stopped_the_vehicle():
    """``speed-limit`` on level snow the HMMWV cannot cross gives no speed and names the cause, the belly the snow
    carries (not merely ``high_centred``, which it also is); so does its row's ``stopped_by``, of the metrics a sweep
    row carries too (``CrossingMetrics.as_dict``)."""
    from snowcontact.planner import speed_limit
    from snowcontact.run_spec import RunSpec

    spec = RunSpec(model="half-mujoco", obstacle="flat", snow_depth_m=1.5, run_up_m=1.0, run_out_m=5.0)
    limit = speed_limit(spec, min_speed_kmh=4.0, max_speed_kmh=6.0)
    assert (limit.acceptable, limit.limited_by) == (False, "belly")
    row = limit.row(spec)
    assert row["at_limit_stopped_by"] == "belly" and row["at_limit_crossed"] is False
