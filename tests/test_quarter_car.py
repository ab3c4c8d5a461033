"""The analytic quarter-car against independent references and physical limits."""

import dataclasses

import numpy as np
import pytest
from scipy import signal

from snowcontact import (
    ParameterError,
    RutMemory,
    SimulationDiverged,
    SnowCover,
    obstacle_scenario,
    simulate,
    state_space,
    vehicle,
)
from snowcontact.quarter_car import simulate_quarter_car_batch
from snowcontact.result import nrmse
from snowcontact.scenario import STEPS_PER_WHEEL_HOP_PERIOD
from snowcontact.terrain import SampledGround

HMMWV = vehicle("hmmwv")
REPORT_SNOW = SnowCover.as_in_report(0.145, 0.25)


@pytest.mark.parametrize("obstacle", ["bump1", "bump3"])
def test_bilateral_rigid_model_is_the_lti_state_space_of_eq1(obstacle):
    base = obstacle_scenario(HMMWV, obstacle, profile="point")
    # lsim holds the input linear between samples: give the model the same ground.
    x_samples = base.speed_mps * base.dt_s * np.arange(base.step_count + 1)
    ground = SampledGround(0.0, base.speed_mps * base.dt_s, base.ground.elevation_m(x_samples))
    scenario = dataclasses.replace(base, ground=ground, tire_contact="bilateral")
    result = simulate(scenario)

    a, b = state_space(HMMWV)
    road = ground.elevation_m(result.x_m)
    outputs = signal.StateSpace(a, b, np.vstack([a[2:3], [[0, 1, 0, 0]]]), np.vstack([b[2:3], [[0]]]))
    _, response, _ = signal.lsim(outputs, road, result.time_s)
    body_accel, wheel_offset = response[:, 0], response[:, 1]
    normal_force = HMMWV.static_load_n + HMMWV.tire_stiffness_n_per_m * (road - wheel_offset)

    def relative_error(value, reference):
        return np.max(np.abs(value - reference)) / np.ptp(reference)

    assert relative_error(result.front["normal_force_n"], normal_force) < 1e-6
    assert relative_error(result.body["body_accel_mps2"], body_accel) < 1e-6
    assert result.front["normal_force_n"].min() < 0.0 or obstacle == "bump3"  # bilateral: the tyre pulls


def test_near_zero_snow_converges_to_rigid_figs_10_11():
    rigid = simulate(obstacle_scenario(HMMWV, "bump3", profile="point"))
    snow = simulate(obstacle_scenario(HMMWV, "bump3", snow=SnowCover.as_in_report(0.05, 0.02), profile="point"))
    assert nrmse(snow.front["normal_force_n"], rigid.front["normal_force_n"]) < 0.02


@pytest.mark.parametrize("snow", [SnowCover(), REPORT_SNOW, SnowCover(0.305, 0.25, memory="plastic")])
@pytest.mark.parametrize("name", ["hmmwv", "lgp"])
def test_static_equilibrium_on_flat_ground_does_not_move(snow, name):
    corner = vehicle(name)
    scenario = obstacle_scenario(corner, "flat", speed_kmh=3.6, run_up_m=2.5, run_out_m=2.5, snow=snow)
    result = simulate(scenario)
    assert result.time_s[-1] == pytest.approx(5.0)
    assert np.max(np.abs(result.body["body_accel_mps2"])) < 1e-6
    np.testing.assert_allclose(result.front["normal_force_n"], corner.static_load_n, rtol=1e-9)


@pytest.mark.parametrize("profile", ["point", "report", "envelope"])
@pytest.mark.parametrize("obstacle", ["bump1", "bump2", "bump3"])
@pytest.mark.parametrize("snow", [SnowCover(), REPORT_SNOW])
def test_halving_dt_changes_the_force_peak_by_under_0p1_percent(profile, obstacle, snow):
    scenario = obstacle_scenario(HMMWV, obstacle, snow=snow, profile=profile, run_up_m=1.0, run_out_m=2.0)
    coarse = simulate(scenario).front["normal_force_n"].max()
    fine = simulate(dataclasses.replace(scenario, dt_s=scenario.dt_s / 2)).front["normal_force_n"].max()
    assert abs(coarse - fine) / fine < 1e-3


def test_unilateral_tire_lifts_off_instead_of_pulling():
    scenario = obstacle_scenario(HMMWV, "bump1", speed_kmh=30.0)
    unilateral = simulate(scenario)
    bilateral = simulate(dataclasses.replace(scenario, tire_contact="bilateral"))
    assert unilateral.front["normal_force_n"].min() == 0.0
    assert bilateral.front["normal_force_n"].min() < 0.0


def test_snow_softens_the_bump_and_leaves_a_rut():
    bare = simulate(obstacle_scenario(HMMWV, "bump1", profile="point"))
    snow = simulate(obstacle_scenario(HMMWV, "bump1", snow=REPORT_SNOW, profile="point"))
    assert np.ptp(snow.front["normal_force_n"]) < np.ptp(bare.front["normal_force_n"])
    law = obstacle_scenario(HMMWV, "bump1", snow=REPORT_SNOW).snow_law
    assert snow.front["sinkage_m"].min() > 0.0 and snow.front["sinkage_m"].max() <= law.max_sinkage_m
    # The tyre stands on compacted snow: surface = ground + depth - sinkage.
    np.testing.assert_allclose(
        snow.front["surface_m"], snow.front["ground_m"] + 0.145 - snow.front["sinkage_m"], atol=1e-12
    )


def test_plastic_single_pass_equals_elastic_and_second_pass_rides_the_rut():
    elastic = obstacle_scenario(HMMWV, "bump3", snow=SnowCover(0.305, 0.25, memory="elastic"))
    plastic = dataclasses.replace(elastic, snow=SnowCover(0.305, 0.25, memory="plastic"))
    rut = RutMemory(0.0, plastic.distance_m, spacing_m=0.001)
    first = simulate(plastic, rut=rut)
    reference = simulate(elastic)
    assert nrmse(first.front["normal_force_n"], reference.front["normal_force_n"]) < 1e-3
    assert rut.sinkage_nodes_m.max() == pytest.approx(first.front["sinkage_m"].max(), rel=1e-3)
    second = simulate(plastic, rut=rut)
    # Same vehicle in its own rut: the load never exceeds what made it by much.
    assert second.front["sinkage_m"].max() <= first.front["sinkage_m"].max() * 1.001
    assert np.all(rut.sinkage_nodes_m >= 0.0)


def test_too_large_dt_is_rejected():
    with pytest.raises(ParameterError, match="dt_s"):
        obstacle_scenario(HMMWV, "bump1", dt_s=0.01)


def test_the_analytic_model_imports_neither_mujoco_nor_trimesh_nor_rerun():
    """``import snowcontact`` loads none of the libraries that take a fresh process seconds (scipy's signal,
    optimize and special packages among them) and an analytic run none of the multibody or recording ones; the
    MuJoCo glue does load MuJoCo, so the check can tell them apart."""
    import subprocess
    import sys

    code = """
import sys
import snowcontact
heavy = ("mujoco", "trimesh", "rerun", "matplotlib", "scipy.signal", "scipy.optimize", "scipy.special")
print(",".join(name for name in heavy if name in sys.modules))
from snowcontact import SnowCover, obstacle_scenario, simulate, vehicle

def loaded():
    return ",".join(name for name in ("mujoco", "trimesh", "rerun") if name in sys.modules)

scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", run_up_m=0.5, run_out_m=0.5, snow=SnowCover(0.145))
simulate(scenario, "quarter")
print(loaded())
import snowcontact.multibody.scenes
print(loaded())
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    imported, analytic, multibody = run.stdout.splitlines()
    assert imported == ""
    assert analytic == ""
    assert "mujoco" in multibody.split(",")


RK4_REAL_AXIS_STABILITY_LIMIT = 2.785
"""RK4 is stable for a decaying mode exp(-lambda t) only while lambda dt stays below this."""


def test_a_batch_scenario_going_unstable_stops_the_batch_at_its_step_naming_it():
    """A 10 g body on the HMMWV's damper decays at c_s / m_s = 4e5 /s: far past RK4's stability at the default
    step, which Scenario bounds by the wheel hop alone. The body passes 1000 g within steps, long before any
    value overflows, and the batch stops there as the scenario alone does."""
    feather_body = dataclasses.replace(HMMWV, sprung_mass_kg=0.01)
    elastic = SnowCover(memory="elastic")
    scenarios = [obstacle_scenario(corner, "bump1", snow=elastic) for corner in (HMMWV, feather_body, vehicle("lgp"))]
    decay_per_s = feather_body.damping_n_s_per_m / feather_body.sprung_mass_kg
    assert decay_per_s * scenarios[1].dt_s > RK4_REAL_AXIS_STABILITY_LIMIT
    with pytest.raises(SimulationDiverged, match=r"quarter-car state \(z_s, z_u, v_s, v_u\) = \(") as alone:
        simulate(scenarios[1])
    with pytest.raises(SimulationDiverged, match=r"batch scenario 1 quarter-car state") as batched:
        simulate_quarter_car_batch(scenarios)
    assert (batched.value.step, batched.value.time_s) == (alone.value.step, alone.value.time_s)
    assert "nan" not in str(batched.value) and "inf" not in str(batched.value)  # caught before it overflowed


def test_the_batch_checks_wheel_acceleration_as_one_scenario_does():
    """An undamped 0.3 kg wheel on the HMMWV's tyre bounces off bump 1's edge at 30 km/h at over 1000 g while the
    body stays near 1 g: the finished run's physical check names the wheel, alone and as scenario 1 of a batch
    (the body's acceleration is checked before the wheel's, so it passed)."""
    feather_wheel = dataclasses.replace(HMMWV, unsprung_mass_kg=0.3, damping_n_s_per_m=0.0)
    options = {"snow": SnowCover(memory="elastic"), "profile": "point", "dt_s": 1e-4}
    scenarios = [obstacle_scenario(corner, "bump1", 30.0, 0.5, 0.5, **options) for corner in (HMMWV, feather_wheel)]
    hop_period_s = 2 * np.pi * np.sqrt(feather_wheel.unsprung_mass_kg / feather_wheel.tire_stiffness_n_per_m)
    assert hop_period_s / options["dt_s"] > 2 * STEPS_PER_WHEEL_HOP_PERIOD  # resolved: the wheel's 1000 g is physics
    with pytest.raises(SimulationDiverged, match=r"\): wheel_accel_mps2 = ") as alone:
        simulate(scenarios[1])
    with pytest.raises(SimulationDiverged, match=r"batch scenario 1 wheel_accel_mps2 = ") as batched:
        simulate_quarter_car_batch(scenarios)
    assert (batched.value.step, batched.value.time_s) == (alone.value.step, alone.value.time_s)
    assert batched.value.quantity.endswith(alone.value.quantity)
    simulate_quarter_car_batch(scenarios[:1])  # the HMMWV's own wheel passes the same crossing
