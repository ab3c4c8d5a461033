"""The belly on deep snow: the snow's Wong pressure carries it, the wheels unload, and both backends agree."""

import math

import numpy as np
import pytest

from snowcontact import SnowCover, obstacle_scenario, simulate, vehicle
from snowcontact.params import BELLY_LENGTH_M, BELLY_MAX_PRESSURE_PER_STRENGTH, BELLY_WIDTH_M

HMMWV = vehicle("hmmwv")


def _scenario(depth_m: float, run_out_m: float = 4.0):
    return obstacle_scenario(HMMWV, "flat", snow=SnowCover(depth_m, 0.25), run_up_m=1.0, run_out_m=run_out_m)


def _deep_run(depth_m: float, backend: str = "compiled"):
    return simulate(_scenario(depth_m), "half-mujoco", backend=backend)


def test_the_belly_presses_the_snow_with_the_wong_pressure_over_its_area():
    """Hand: 1.5 m of 0.25 g/cm^3 snow, CRREL final density 0.5: z_w = 0.75 m, P_w = 48.36 kPa x 0.25 = 12.09 kPa.
    A belly pressed 0.34 m into it bears P_w ln(0.75 / 0.41) = 7.30 kPa; the half-car's share of the 1.49 m x
    2.83 m belly, 2.11 m^2, carries 15.4 kN. Pressed through z_w, the pressure is held at 4 P_w."""
    from snowcontact import resolve_run
    from snowcontact.multibody.prepare import prepare_run

    run = prepare_run(resolve_run(_scenario(1.5), "half-mujoco"))
    contact = run.contact
    top = float(contact.window.sample(np.array(2.0), contact.window.snow_top_m))
    area_m2 = BELLY_WIDTH_M * BELLY_LENGTH_M / 2
    assert contact.belly_area_m2 == pytest.approx(area_m2)
    pressure_pa = 12.09e3 * math.log(0.75 / (0.75 - 0.34))
    assert float(contact.belly_forces_n(np.array(2.0), np.array(top - 0.34))[0]) == pytest.approx(
        area_m2 * pressure_pa, rel=1e-6
    )
    assert float(contact.belly_forces_n(np.array(2.0), np.array(top + 0.01))[0]) == 0.0
    held = float(contact.belly_forces_n(np.array(2.0), np.array(top - 0.9))[0])
    assert held == pytest.approx(area_m2 * BELLY_MAX_PRESSURE_PER_STRENGTH * 12.09e3, rel=1e-9)


def test_in_deep_snow_the_belly_carries_the_weight_the_wheels_lose():
    """In 1.5 m of snow the tyres sink until the belly rests on the snow: it carries two thirds of the half-car,
    and the belly's load and the tyres' vertical forces together carry the weight the tyres carry on bare ground
    (the whole vehicle's vertical equilibrium, averaged over the body's bounce on the snow from 2 m on, until it
    stops: ``test_deep_snow``). In 0.5 m the belly clears the snow."""
    assert np.max(_deep_run(0.5).body["belly_load_n"]) == 0.0
    bare = simulate(obstacle_scenario(HMMWV, "flat", run_up_m=1.0, run_out_m=2.0), "half-mujoco")
    weight_n = float(sum(w["vertical_force_n"] for w in bare.wheels.values())[-1])
    deep = simulate(_scenario(1.5, run_out_m=12.0), "half-mujoco")
    settled = deep.x_m > 2.0
    belly_n = deep.body["belly_load_n"][settled]
    tyres_n = sum(w["vertical_force_n"][settled] for w in deep.wheels.values())
    assert float(np.mean(belly_n)) > 0.5 * weight_n
    assert float(np.mean(belly_n + tyres_n)) == pytest.approx(weight_n, rel=0.01)
    assert np.all(deep.body["belly_drag_n"][settled] > 0.0)


@pytest.mark.slow  # 35 s; the quick suite compares the belly's forces state by state (test_native_outputs)
def test_the_belly_on_the_snow_is_the_same_on_both_backends():
    # A 1.5 m run in 1.5 m of snow, short and on 60 rays because the Python reference root-finds every square-root
    # ray at every state: the tyres sink and the belly meets the snow from the start.
    from snowcontact import VehicleSetup

    scenario, setup = _scenario(1.5, run_out_m=0.5), VehicleSetup(ray_count=60)
    python, compiled = (
        simulate(scenario, "half-mujoco", backend=backend, setup=setup) for backend in ("python", "compiled")
    )
    assert np.max(python.body["belly_load_n"]) > 0.0
    for name in ("belly_load_n", "belly_drag_n", "speed_mps"):
        np.testing.assert_allclose(compiled.body[name], python.body[name], rtol=1e-9, atol=1e-6, err_msg=name)
    # The tyres buried past their centres, the rear one in the front's rut (its CRREL trailing resistance).
    assert np.max(python.wheels["front"]["sinkage_m"]) > HMMWV.tire_radius_m
    for wheel in ("front", "rear"):
        for name in ("motion_resistance_n", "longitudinal_force_n", "normal_force_n"):
            np.testing.assert_allclose(
                compiled.wheels[wheel][name], python.wheels[wheel][name], rtol=1e-9, atol=1e-6, err_msg=name
            )


def test_a_point_tyre_quarter_car_gets_stuck_in_deep_level_snow():
    """In 1.2 m of level snow the belly rests on the snow and the tyre unloads until its traction no longer
    meets its resistance (Bekker's compaction and the belly's drag): the driven quarter-car stops. In 0.8 m the
    belly clears and it crosses. (The default radial half-car: ``test_deep_snow``.)"""
    from snowcontact import VehicleSetup

    point = VehicleSetup("point", "normal", "torque")
    runs = {
        depth_m: simulate(_scenario(depth_m, run_out_m=20.0), "quarter-mujoco", setup=point) for depth_m in (0.8, 1.2)
    }
    assert runs[0.8].crossed and np.max(runs[0.8].body["belly_load_n"]) == 0.0
    stuck = runs[1.2]
    assert not stuck.crossed and stuck.stopped_at_m is not None
    assert stuck.body["belly_load_n"][-1] > 0.3 * HMMWV.static_load_n


@pytest.mark.parametrize("model", ["quarter-mujoco", "half-mujoco"])
@pytest.mark.parametrize("depth_m", [1.0, 1.5])
def test_a_run_in_snow_that_carries_the_belly_starts_at_rest_on_tyres_and_belly(model, depth_m):
    """Where the tyres' statics alone leave the belly in the snow, the start rests on both: the tyres' vertical
    forces and the belly's support sum to the weight (they summed to 1.33 and 2 times it at 1.0 and 1.5 m, and
    at 1.5 m the jolt lifted the rear wheel), each tyre carrying less than its static load, and the body barely
    moves over the first 0.1 s (its wheels 4 mm as they roll into the snow, 4.7 cm at 1.5 m before)."""
    from snowcontact.models import model_named

    result = simulate(_scenario(depth_m, run_out_m=1.0), model)
    corners = model_named(model).corners(HMMWV)
    weight_n = sum(corner.static_load_n for corner in corners)
    tyres_n = [wheel["vertical_force_n"][0] for wheel in result.wheels.values()]
    belly_n = result.body["belly_load_n"][0]
    assert belly_n > 0.1 * weight_n
    assert sum(tyres_n) + belly_n == pytest.approx(weight_n, rel=1e-9)
    assert all(tyre_n < corner.static_load_n for tyre_n, corner in zip(tyres_n, corners, strict=True))
    early = result.time_s < 0.1
    for wheel in result.wheels.values():
        assert np.ptp(wheel["wheel_z_m"][early]) < 5e-3 and np.min(wheel["normal_force_n"]) > 0.0


def test_a_full_car_on_snow_deeper_on_one_side_starts_with_its_weight_and_moments_balanced(tmp_path):
    """A 2-D survey 1.0 m deep under the right track and 1.4 m under the left: the tyres and the belly carry the
    weight, and the left and right tracks' and the front and rear axles' loads each balance theirs, the body placed
    by its heave, pitch and roll (four wheel heights solved apart placed the body off them: the rear right tyre
    carried 25 kN of the 27.6 kN weight and the loads summed to 1.5 times it)."""
    from snowcontact import resolve_run
    from snowcontact.models import model_named
    from snowcontact.multibody.prepare import prepare_run
    from snowcontact.scenario import survey_scenario
    from snowcontact.terrain import read_terrain_file

    path = tmp_path / "drift.csv"
    rows = [f"{y:g},{x:g},0,{1.2 + 0.2 * y:g},0.25" for y in (-1, -0.5, 0, 0.5, 1) for x in np.arange(-6, 6.01, 0.5)]
    path.write_text("y_m,x_m,ground_m,snow_depth_m,snow_density_gcc\n" + "\n".join(rows) + "\n")
    scenario = survey_scenario(HMMWV, read_terrain_file(path), speed_kmh=8.0)
    run = prepare_run(resolve_run(scenario, "full-mujoco"))
    weights_n = np.array([corner.static_load_n for corner in model_named("full-mujoco").corners(HMMWV)])
    excess_n, belly_n = np.zeros(weights_n.size), 0.0
    for contact, (_, wheels) in zip(run.contacts, run.tracks, strict=True):
        x, z = contact.wheel_positions(run.data)
        forces = contact.evaluate(x, z, contact.belly_point(run.data))
        excess_n[wheels] = forces.fz_n + forces.belly_load_n - weights_n[wheels]
        belly_n += float(np.sum(forces.belly_load_n))
    assert belly_n > 0.3 * weights_n.sum()
    (_, left), (_, right) = run.tracks
    rear = [wheel for wheel in range(weights_n.size) if wheel not in (left[0], right[0])]
    for wheels in (left, right, rear):
        assert abs(excess_n[wheels].sum()) < 1e-9 * weights_n.sum(), excess_n
