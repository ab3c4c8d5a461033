"""MuJoCo quarter-car and half-car against the analytic model and physical limits."""

import contextlib

import mujoco
import numpy as np
import pytest

from snowcontact import RutMemory, SnowCover, obstacle_scenario, simulate, vehicle
from snowcontact.multibody.contact import passive_callback
from snowcontact.result import nrmse
from snowcontact.tire import VehicleSetup
from snowcontact.vehicles import HalfCar

REPORT = VehicleSetup.as_in_report()
"""The report's tyre and drive: these tests check the report's model in MuJoCo."""

HMMWV = vehicle("hmmwv")
SNOW = SnowCover(0.145, 0.25)


@pytest.mark.parametrize("snow", [SnowCover(), SNOW], ids=["bare", "snow"])
@pytest.mark.parametrize("obstacle", ["bump1", "bump2", "bump3"])
def test_quarter_mujoco_wong_matches_the_analytic_quarter_car(obstacle, snow):
    scenario = obstacle_scenario(HMMWV, obstacle, snow=snow, run_up_m=1.0, run_out_m=2.0)
    analytic = simulate(scenario)
    multibody = simulate(scenario, "quarter-mujoco", "wong", setup=REPORT)
    np.testing.assert_allclose(multibody.time_s, analytic.time_s, atol=1e-9)
    assert nrmse(multibody.front["normal_force_n"], analytic.front["normal_force_n"]) <= 0.01
    assert nrmse(multibody.body["body_accel_mps2"], analytic.body["body_accel_mps2"]) <= 0.01
    assert nrmse(multibody.front["wheel_accel_mps2"], analytic.front["wheel_accel_mps2"]) <= 0.01


def test_quarter_mujoco_report_and_envelope_profiles_match_too():
    for profile in ("report", "envelope"):
        scenario = obstacle_scenario(HMMWV, "bump1", snow=SNOW, profile=profile, run_up_m=1.0, run_out_m=2.0)
        multibody = simulate(scenario, "quarter-mujoco", setup=REPORT)
        assert nrmse(multibody.front["normal_force_n"], simulate(scenario).front["normal_force_n"]) <= 0.01


def test_native_contact_on_bump1_gives_the_envelope_peak_within_10_percent():
    bump1 = obstacle_scenario(HMMWV, "bump1", profile="point", run_up_m=1.0, run_out_m=2.0)
    native = simulate(bump1, "quarter-mujoco", "native")
    analytic = simulate(obstacle_scenario(HMMWV, "bump1", profile="envelope", run_up_m=1.0, run_out_m=2.0))
    # 12.0 against 13.1 kN. Both peak as the tyre meets the bump's leading corner, where a sphere pressed 21 mm
    # into the ground (two contacts, each a k_u spring along its normal) and a vertical spring under the centre
    # of a rigid circle differ most. (Within 3.6 % while native contact carried a 180 kg added mass on the wheel,
    # tests/test_native_hop.py.)
    assert native.front["normal_force_n"].max() == pytest.approx(analytic.front["normal_force_n"].max(), rel=0.10)
    point = simulate(bump1)
    # The round wheel is far from the point follower: native contact widens the bump by itself.
    assert abs(native.front["normal_force_n"].max() - analytic.front["normal_force_n"].max()) < abs(
        native.front["normal_force_n"].max() - point.front["normal_force_n"].max()
    )


def test_half_car_static_loads_follow_the_weight_distribution():
    half = HalfCar.from_front_corner(HMMWV)
    scenario = obstacle_scenario(HMMWV, "flat", run_up_m=1.0, run_out_m=1.0)
    result = simulate(scenario, "half-mujoco", setup=REPORT)
    g = 9.80665
    for wheel, corner in (("front", half.front), ("rear", half.rear)):
        expected = (corner.sprung_mass_kg + corner.unsprung_mass_kg) * g
        np.testing.assert_allclose(result.wheels[wheel]["normal_force_n"], expected, rtol=0.005)
    # 51.8 % of the body on the front axle (the README's readings, N8).
    assert half.front.sprung_mass_kg / half.sprung_mass_kg == pytest.approx(0.518, abs=0.001)


def test_rear_wheel_lighter_than_front_adds_no_sinkage_to_the_front_rut():
    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(HMMWV, "flat", snow=snow, run_up_m=1.0, run_out_m=1.0)
    half = HalfCar.from_front_corner(HMMWV)
    assert half.rear.static_ground_pressure_pa < half.front.static_ground_pressure_pa
    rut = RutMemory(-5.0, 8.0, spacing_m=0.002)
    result = simulate(scenario, "half-mujoco", rut=rut, setup=REPORT)
    front, rear = result.wheels["front"], result.wheels["rear"]
    rear_x = result.x_m - half.wheelbase_m
    in_rut = (rear_x > 0.2) & (rear_x < 1.8)
    front_rut_at_rear = np.interp(rear_x[in_rut], result.x_m, front["sinkage_m"])
    np.testing.assert_allclose(rear["sinkage_m"][in_rut], front_rut_at_rear, rtol=1e-6)
    np.testing.assert_allclose(np.interp(rear_x[in_rut], rut.x_m, rut.sinkage_nodes_m), front_rut_at_rear, rtol=1e-6)
    # The lighter rear wheel rides the rut rigidly: it carries its weight on it.
    assert rear["normal_force_n"][in_rut].mean() == pytest.approx(
        (half.rear.sprung_mass_kg + half.rear.unsprung_mass_kg) * 9.80665, rel=0.005
    )


def test_second_pass_in_old_ruts_sinks_no_deeper():
    snow = SnowCover(0.305, 0.25, memory="plastic")
    scenario = obstacle_scenario(HMMWV, "bump3", snow=snow, run_up_m=1.0, run_out_m=1.0)
    rut = RutMemory(-5.0, 10.0)
    first = simulate(scenario, "half-mujoco", rut=rut, setup=REPORT)
    depth_after_first = rut.sinkage_nodes_m.copy()
    second = simulate(scenario, "half-mujoco", rut=rut, setup=REPORT)
    assert second.wheels["front"]["sinkage_m"].max() <= first.wheels["front"]["sinkage_m"].max() * 1.001
    assert np.all(rut.sinkage_nodes_m >= depth_after_first)
    assert np.ptp(second.wheels["front"]["normal_force_n"]) != np.ptp(first.wheels["front"]["normal_force_n"])


def test_same_run_twice_is_bit_identical():
    scenario = obstacle_scenario(HMMWV, "bump2", snow=SnowCover(0.145, 0.25, memory="plastic"), run_out_m=1.0)
    first = simulate(scenario, "half-mujoco", setup=REPORT).columns()
    second = simulate(scenario, "half-mujoco", setup=REPORT).columns()
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)


def test_callback_is_removed_when_an_exception_flies():
    def callback(model, data):
        pass

    with pytest.raises(RuntimeError), passive_callback(callback):
        assert mujoco.get_mjcb_passive() is callback
        raise RuntimeError("boom")
    assert mujoco.get_mjcb_passive() is None


def test_native_contact_refuses_snow():
    with pytest.raises(ValueError, match="ground_contact"):
        simulate(obstacle_scenario(HMMWV, "bump1", snow=SNOW), "quarter-mujoco", "native")


@pytest.mark.parametrize("model", ["quarter-mujoco", "half-mujoco"])
def test_compiled_callback_gives_the_python_trajectories_and_rut(model):
    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(HMMWV, "bump1", snow=snow, profile="envelope", run_up_m=1.0, run_out_m=1.0)
    ruts = {backend: RutMemory(-5.0, 10.0) for backend in ("python", "compiled")}
    runs = {backend: simulate(scenario, model, rut=ruts[backend], backend=backend, setup=REPORT) for backend in ruts}
    python, compiled = runs["python"].columns(), runs["compiled"].columns()
    for name in python:
        scale = max(np.max(np.abs(python[name])), 1e-9)
        assert np.max(np.abs(python[name] - compiled[name])) <= 1e-12 * scale, name
    np.testing.assert_allclose(ruts["compiled"].sinkage_nodes_m, ruts["python"].sinkage_nodes_m, rtol=0, atol=1e-15)
    assert mujoco.get_mjcb_passive() is None


def test_compiled_runs_on_concurrent_threads_match_serial_runs():
    from concurrent.futures import ThreadPoolExecutor

    scenarios = [
        obstacle_scenario(HMMWV, bump, snow=SnowCover(depth, 0.25, memory=memory), run_up_m=0.5, run_out_m=1.0)
        for bump in ("bump1", "bump3")
        for depth in (0.0, 0.145)
        for memory in ("elastic", "plastic")
    ]
    serial = [simulate(s, "half-mujoco", setup=REPORT).columns() for s in scenarios]
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda s: simulate(s, "half-mujoco", setup=REPORT).columns(), scenarios))
    for one, other in zip(serial, threaded, strict=True):
        for name in one:
            np.testing.assert_array_equal(one[name], other[name], err_msg=name)
    assert mujoco.get_mjcb_passive() is None


def test_snow_field_passes_in_the_old_track_and_beside_it():
    from snowcontact import SnowField

    corner = vehicle("lgp")
    snow = SnowCover(0.305, 0.25, memory="plastic")
    scenario = obstacle_scenario(corner, "bump3", 16.0, 1.0, 1.0, snow=snow)
    field = SnowField(scenario, -6.0, 12.0)
    width = corner.tire_width_m

    def drive(y_m):
        return simulate(scenario, "half-mujoco", setup=REPORT, field=field, lateral_offset_m=y_m)

    before = field.sinkage_m.copy()
    first = drive(0.0)
    covered = np.abs(field.y_m) <= width / 2
    assert np.all(field.sinkage_m[~covered] == before[~covered])  # only the strips under the tyres
    track = field.sinkage_m[covered][0].copy()
    assert np.all(field.sinkage_m[covered] == track)  # a uniform footprint on virgin snow: one rut
    beside = drive(0.6)  # clear of the first track: fresh snow
    np.testing.assert_array_equal(beside.wheels["front"]["normal_force_n"], first.wheels["front"]["normal_force_n"])
    rut = RutMemory(field.x_m[0], field.x_m[-1])
    rut.sinkage_nodes_m[:] = track
    again = drive(0.0)  # in the old track: the same normal force as passing over its RutMemory (the point tyre's
    # compaction reads the strips two nodes ahead, the rut where it stands: the resistances differ by a few mm)
    direct = simulate(scenario, "half-mujoco", rut=rut, setup=REPORT)
    np.testing.assert_array_equal(again.wheels["front"]["normal_force_n"], direct.wheels["front"]["normal_force_n"])
    assert not np.array_equal(again.wheels["front"]["normal_force_n"], first.wheels["front"]["normal_force_n"])


def test_multithreaded_rollout_with_the_compiled_contact():
    from mujoco import rollout

    from snowcontact import resolve_run
    from snowcontact.multibody.plugin import bound_contacts
    from snowcontact.multibody.prepare import prepare_run

    scenario = obstacle_scenario(HMMWV, "bump1", snow=SNOW, run_up_m=0.5, run_out_m=0.5)
    run = prepare_run(resolve_run(scenario, "half-mujoco", setup=REPORT))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(run.mj_model, spec))
    mujoco.mj_getState(run.mj_model, run.data, initial, spec)
    starts = np.tile(initial, (4, 1))
    starts[:, 1 + run.mj_model.joint("heave").qposadr[0]] += np.array([0.0, 0.01, 0.02, 0.03])  # four drops
    datas = [mujoco.MjData(run.mj_model) for _ in range(2)]
    with contextlib.ExitStack() as stack:  # the threads share the rut, which they only read
        for data in datas:
            stack.enter_context(bound_contacts(run.contacts, run.mj_model, data, commits=False))
        threaded, _ = rollout.rollout(run.mj_model, datas, starts, nstep=run.steps)
    with bound_contacts(run.contacts, run.mj_model, run.data, commits=False):
        serial, _ = rollout.rollout(run.mj_model, run.data, starts, nstep=run.steps)
    np.testing.assert_array_equal(threaded, serial)
    assert not np.array_equal(threaded[0], threaded[3])
    # Without snow forces the body would fall through the ground: it stays up.
    heave = 1 + run.mj_model.joint("heave").qposadr[0]
    assert np.all(threaded[:, -1, heave] > -0.2)
    assert mujoco.get_mjcb_passive() is None
