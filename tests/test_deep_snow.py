"""Deep level snow: a buried radial tyre pushes back what it compacts, the wheels behind meet the resistance field
data find in a rut (CRREL 95-7, eq. 8), and the default HMMWV gets stuck where the snow carries its belly."""

import mujoco
import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.multibody.plugin import OUTPUT_NAMES, bound_contacts
from snowcontact.multibody.prepare import prepare_run
from snowcontact.params import ROLLING_RESISTANCE_COEFFICIENT, TRAILING_DEPTH_SCALE_M, snow_strength_pa
from snowcontact.runs import resolve_run
from snowcontact.snow import bulldozing_resistance_n, compaction_resistance_n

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


def test_bulldozing_resistance_by_hand():
    """Wong's b (0.67 c z K_pc + 0.5 gamma z^2 K_pgamma) at 20 degrees: K_pc = (N_c - tan 20) cos^2 20 = (17.69 -
    0.36397) 0.88302 = 15.30, K_pgamma = (2 N_gamma / tan 20 + 1) cos^2 20 = (2 x 3.64 / 0.36397 + 1) 0.88302 =
    18.54; a 0.33 m tyre pushing 0.1 m of 0.25 g/cm^3 snow (gamma = 250 x 9.80665 N/m^3), c = 1 kPa:
    0.33 (0.67 x 1000 x 0.1 x 15.30 + 0.5 x 2451.7 x 0.01 x 18.54) = 0.33 (1025.1 + 227.3) = 413.3 N. A face from
    0.13 m to 0.6 m below the surface meets the passive pressure integrated over those depths: the surface's
    formula at 0.6 m less that at 0.13 m."""
    strength_pa = snow_strength_pa(0.25)

    def by_hand_n(depth_m):
        return 0.33 * (0.67 * 1000 * depth_m * 15.30 + 0.5 * 250 * 9.80665 * depth_m**2 * 18.54)

    assert by_hand_n(0.1) == pytest.approx(413.3, abs=0.1)
    assert bulldozing_resistance_n(0.33, strength_pa, 0.1) == pytest.approx(by_hand_n(0.1), rel=1e-3)
    assert bulldozing_resistance_n(0.33, strength_pa, 0.6, 0.13) == pytest.approx(
        by_hand_n(0.6) - by_hand_n(0.13), rel=1e-3
    )
    assert bulldozing_resistance_n(0.33, strength_pa, np.array([0.0, -0.2, 0.1]), 0.2).tolist() == [0.0] * 3


def _zero_bulldozing(monkeypatch):
    import snowcontact.snow

    monkeypatch.setattr(snowcontact.snow, "BULLDOZING_COHESIVE_PA", 0.0)
    monkeypatch.setattr(snowcontact.snow, "BULLDOZING_WEIGHT_PER_M", 0.0)


def test_a_tyre_buried_past_its_centre_bulldozes_the_snow_above_it(monkeypatch):
    """The default half-car in 1.2 m of snow (z_w 0.6 m), its wheels' centres held below the snow's top:
    - 0.1 m below: the front wheel pushes the 0.1 m above its centre (413 N, the test above, on a 0.33 m tyre);
      the rear, which meets a rut 3 cm deep a radius ahead of it, the 7 cm above its centre over that rut;
    - 0.05 m above: none;
    - 1.25 m below, 5 cm under the ground (as at a step taller than its centre): the snow between its top, 0.78 m
      down, and the ground, 1.2 m down (the rear over its rut).
    Each wheel's resistance, and what the rays do not push back, gains it, and its share of the belly's drag,
    which, pressed 5 cm beyond z_w (the snow its compaction cannot absorb), gains the bulldozing of those 5 cm
    over its width."""
    contact = prepare_run(resolve_run(_level(1.2), "half-mujoco", "wong", VehicleSetup())).contact
    x = np.array([3.0, 3.0 - 3.302])  # the wheelbase
    met_ahead_m = 0.03
    radius_m = contact.tire.radius_m
    contact.ruts.met_ruts[1].commit(x[1] + radius_m - 0.1, x[1] + radius_m + 0.1, met_ahead_m, met_ahead_m)
    strength_pa, max_sinkage_m, width_m = snow_strength_pa(0.25), 1.2 * (1 - 0.25 / 0.5), contact.tire_width_m
    belly = (1.5, 1.2 - max_sinkage_m - 0.05)
    pushed_n = bulldozing_resistance_n(contact.belly_width_m, strength_pa, 0.05) / 2
    expected_n = {  # by centre depth: the front's and the rear's bulldozing
        0.1: [bulldozing_resistance_n(width_m, strength_pa, 0.1), bulldozing_resistance_n(width_m, strength_pa, 0.07)],
        -0.05: [0.0, 0.0],
        1.25: [
            bulldozing_resistance_n(width_m, strength_pa, 1.2, 1.25 - radius_m),
            bulldozing_resistance_n(width_m, strength_pa, 1.2 - met_ahead_m, 1.25 - met_ahead_m - radius_m),
        ],
    }
    assert expected_n[0.1][0] == pytest.approx(413.3 * width_m / 0.33, rel=1e-3)
    forces = {}
    for bulldozing in (True, False):
        if not bulldozing:
            _zero_bulldozing(monkeypatch)
        forces[bulldozing] = {d: contact.evaluate(x, np.full(2, 1.2 - d), belly) for d in expected_n}
    for depth_m, wheels_n in expected_n.items():
        gained_n = forces[True][depth_m].motion_resistance_n - forces[False][depth_m].motion_resistance_n
        np.testing.assert_allclose(gained_n, np.array(wheels_n) + pushed_n, rtol=1e-9, err_msg=str(depth_m))
        pushed_back_n = forces[False][depth_m].fx_n - forces[True][depth_m].fx_n  # applied at the wheels
        np.testing.assert_allclose(pushed_back_n, gained_n, rtol=1e-9, err_msg=str(depth_m))


def test_the_plugin_bulldozes_as_the_reference(monkeypatch):
    """The plugin's outputs with the wheels buried past their centres (the rear in the front's rut), then deeper
    than the ground and the belly pressed beyond z_w, are ``evaluate``'s (the native/reference agreement of
    ``tests/test_native_outputs.py``), and include bulldozing."""
    run = prepare_run(resolve_run(_level(1.2), "half-mujoco", "wong", VehicleSetup()))
    mj_model, data, contact = run.mj_model, run.data, run.contact
    travel, heave = (mj_model.joint(name).qposadr[0] for name in ("travel", "heave"))
    start = data.qpos.copy()
    start[travel] += 3.5  # the rear wheel past the front's run-in rut
    data.qpos[:] = start
    mujoco.mj_kinematics(mj_model, data)
    ahead_m = contact.wheel_positions(data)[0][1] + contact.tire.radius_m
    contact.ruts.met_ruts[1].commit(ahead_m - 0.3, ahead_m + 0.3, 0.02, 0.05)
    assert contact.ruts.rut_m(np.array(ahead_m), contact.ruts.met_ruts[1]) > 0.02
    states = []
    with bound_contacts([contact], mj_model, data, commits=False) as (recorder,):
        for lowered_m in (0.1, 0.5, 1.25):
            data.qpos[:] = start
            data.qpos[heave] -= lowered_m
            recorded = dict(zip(OUTPUT_NAMES, recorder.record(mj_model, data), strict=False))
            states.append((*contact.wheel_positions(data), contact.belly_point(data)))
            forces = contact.evaluate(*states[-1])
            for name in ("motion_resistance_n", "fx_n", "belly_drag_n"):
                np.testing.assert_allclose(recorded[name], getattr(forces, name), rtol=1e-12, atol=1e-9)
    assert np.all(states[0][1] < 1.2) and np.all(states[-1][1] < 0.0)  # buried; under the ground
    assert 1.2 - states[1][2][1] > 0.6 + 0.01  # the belly beyond z_w = 0.6 m
    evaluated = [contact.evaluate(*state).motion_resistance_n for state in states]
    _zero_bulldozing(monkeypatch)
    for state, resistance_n in zip(states, evaluated, strict=True):
        assert np.all(resistance_n > contact.evaluate(*state).motion_resistance_n + 50.0)


def test_the_default_hmmwv_gets_stuck_where_the_snow_carries_its_belly():
    """Defaults (radial tyre, torque drive, plastic snow): in 1.5 m of 0.25 g/cm^3 level snow the tyres sink until
    the belly rests on the snow, which carries most of the weight; the unloaded wheels' traction no longer meets
    their compaction, the front's bulldozing, the rear's rut resistance and the belly's drag, and the half-car
    stops. In 0.6 m it crosses."""
    deep = simulate(_level(1.5, run_out_m=8.0), "half-mujoco")
    assert not deep.crossed and deep.stopped_at_m is not None
    tyres_n = sum(wheel["vertical_force_n"][-1] for wheel in deep.wheels.values())
    assert deep.body["belly_load_n"][-1] > tyres_n
    shallow = simulate(_level(0.6, run_out_m=4.0), "half-mujoco")
    assert shallow.crossed and np.max(shallow.body["belly_load_n"]) == 0.0


def test_the_default_hmmwv_crosses_the_depth_the_readme_states_and_no_more():
    """The README's "Where the default HMMWV gets stuck": holding 8 km/h in level 0.25 g/cm^3 snow (``mobility``'s
    runs) the default half-car crosses 1.05 m, with the snow above its front tyres' centres (bulldozing); in 1.1 m it
    gets through the 7 m run at 0.70 of its speed and still slowing, by traction: it does not hold its speed, and
    stops further on."""
    from snowcontact.mobility import STEADY_FROM_M, holds_speed, mobility_result, mobility_run
    from snowcontact.ride import stop_cause

    crossed = mobility_result("hmmwv", 0.25, 1.05)
    assert crossed.crossed and holds_speed(crossed)
    assert np.min(1.05 - crossed.wheels["front"]["wheel_z_m"][crossed.x_m > STEADY_FROM_M]) > 0.03
    slowing = mobility_result("hmmwv", 0.25, 1.1)
    assert slowing.crossed and not holds_speed(slowing)
    assert slowing.body["speed_mps"][-1] < 0.75 * slowing.scenario.speed_mps
    assert stop_cause(slowing) == "traction" and not mobility_run("hmmwv", 0.25, 1.1).crossed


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
