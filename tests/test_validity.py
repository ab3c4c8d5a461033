"""The model's limits said out loud: high-centring, ride measures where they mean something, validity warnings."""

import csv
import re
from dataclasses import replace

import numpy as np
import pytest

from snowcontact import ParameterError, RunSpec, SnowCover, obstacle_scenario, road_scenario, simulate, vehicle
from snowcontact.cli import main
from snowcontact.planner import speed_limit
from snowcontact.ride import RunTally, belly_clearance_m, crossing_metrics
from snowcontact.validity import validity_warnings

HMMWV = vehicle("hmmwv")
SHORT = {"run_up_m": 1.0, "run_out_m": 1.0}


def test_belly_clearance_on_flat_snow_is_the_clearance_minus_the_sinkage():
    # Hand: the tyre stands on the rut bottom, ground + h - d; the belly is c above it,
    # the virgin snow between the tracks is at ground + h: clearance c - d.
    scenario = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.305, 0.25), **SHORT)
    result = simulate(scenario)
    d = result.front["sinkage_m"]
    np.testing.assert_allclose(belly_clearance_m(result), HMMWV.ground_clearance_m - d, atol=1e-9)
    # Static sinkage d = z_w (1 - exp(-P/P_w)), z_w = 0.305 (1 - 0.25/0.50), P/P_w = 55/12.09.
    static_d = 0.1525 * (1 - np.exp(-55e3 / 12090.0))
    assert d[0] == pytest.approx(static_d, rel=1e-6)


@pytest.mark.parametrize("model", ["quarter", "half-mujoco"])
def test_snow_deeper_than_the_clearance_high_centres_and_shallow_snow_does_not(model, tmp_path, capsys):
    deep = simulate(obstacle_scenario(HMMWV, "flat", snow=SnowCover(1.2, 0.25), **SHORT), model)
    shallow = simulate(obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, 0.25), **SHORT), model)
    assert crossing_metrics(deep).high_centred and not crossing_metrics(shallow).high_centred
    out = tmp_path / "sweep.csv"
    argv = ["--model", model, "--obstacle", "flat", "--run-up-m", "1", "--run-out-m", "1"]
    assert main(["sweep", *argv, "--snow-depth-m", "0.145,1.2", "--out", str(out), "--workers", "1"]) == 0
    assert [row["high_centred"] for row in csv.DictReader(out.open())] == ["False", "True"]
    assert main(["run", *argv, "--snow-depth-m", "1.2"]) == 0
    assert "HIGH-CENTRED" in capsys.readouterr().out


def test_speed_limit_of_a_high_centred_vehicle_is_none_with_the_reason(tmp_path, capsys):
    spec = RunSpec(obstacle="bump1", snow_depth_m=1.2, **SHORT)
    limit = speed_limit(spec, max_speed_kmh=10.0)
    assert (limit.acceptable, limit.limited_by) == (False, "high_centred")
    assert limit.row(spec)["speed_limit_kmh"] == 0.0
    fine = speed_limit(replace(spec, snow_depth_m=0.145), max_speed_kmh=10.0)
    assert fine.acceptable and fine.limited_by == "none"
    out = tmp_path / "limits.csv"
    argv = ["speed-limit", "--snow-depth-m", "0.145,1.2", "--max-speed-kmh", "6", "--run-up-m", "1", "--run-out-m", "1"]
    assert main([*argv, "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [row["limited_by"] for row in rows] == ["none", "high_centred"]
    assert rows[0]["warnings"] == "" and "high-centred" in rows[1]["warnings"]
    printed = capsys.readouterr()
    assert "none (limited by high_centred" in printed.out
    (line,) = [line for line in printed.err.splitlines() if "high-centred" in line]  # as its row's warnings say
    assert line.startswith("snowcontact: warning: hmmwv quarter snow 1.2 m at the limit: high-centred")


def test_absorbed_power_of_a_road_is_rated_over_the_road_and_not_the_run_up():
    corner = vehicle("hmmwv")
    base = road_scenario(corner, "D", length_m=40.0, seed=2, speed_kmh=20.0, run_up_m=5.0, snow=SnowCover())
    doubled = road_scenario(corner, "D", length_m=40.0, seed=2, speed_kmh=20.0, run_up_m=10.0, snow=SnowCover())
    first, second = crossing_metrics(simulate(base)), crossing_metrics(simulate(doubled))
    assert first.absorbed_power_w > 0.0
    assert second.absorbed_power_w == pytest.approx(first.absorbed_power_w, rel=0.01)
    assert second.weighted_rms_accel_mps2 == pytest.approx(first.weighted_rms_accel_mps2, rel=0.01)
    # The same road: its elevation is shifted by the run-up, nothing else.
    x = np.linspace(0.0, 40.0, 401)
    np.testing.assert_allclose(base.ground.elevation_m(x + 5.0), doubled.ground.elevation_m(x + 10.0), atol=1e-15)
    # An obstacle crossing is a transient: rated by its shock, no absorbed power.
    crossing = crossing_metrics(simulate(obstacle_scenario(corner, "bump1", **SHORT)))
    assert crossing.absorbed_power_w is None and crossing.weighted_rms_accel_mps2 is None


def _warnings(scenario, model="quarter"):
    result = simulate(scenario, model)
    run = RunTally.of(result)
    return validity_warnings(run, run.metrics())


INSIDE = obstacle_scenario(HMMWV, "bump3", snow=SnowCover(0.145, 0.25), **SHORT)
LIFTING_OFF = obstacle_scenario(HMMWV, "bump1", speed_kmh=16.0, profile="point", **SHORT)
WARNINGS = [
    ("the tyre pulled on the ground", replace(LIFTING_OFF, tire_contact="bilateral")),
    ("the wheel left the ground", LIFTING_OFF),
    ("high-centred", replace(INSIDE, snow=SnowCover(1.2, 0.25))),
    ("deeper than the ground clearance", replace(INSIDE, snow=SnowCover(0.5, 0.25))),
    ("outside the 10-37 cm", replace(INSIDE, snow=SnowCover(0.05, 0.25))),
    ("outside the 0.11-0.25 g/cm^3", replace(INSIDE, snow=SnowCover(0.145, 0.35))),
    ("static ground pressure 100 kPa", obstacle_scenario(vehicle("hmmwv", 100.0), "bump3", snow=SnowCover(0.145))),
    ("above the report's test speeds", replace(INSIDE, speed_kmh=24.0)),
    ("less than one period of the body's bounce", obstacle_scenario(HMMWV, "flat", run_up_m=0.5, run_out_m=0.5)),
]


@pytest.mark.parametrize(("text", "scenario"), WARNINGS, ids=[text for text, _ in WARNINGS])
def test_each_warning_is_triggered_where_the_run_leaves_the_model(text, scenario):
    assert any(text in warning for warning in _warnings(scenario)), _warnings(scenario)


def test_the_lift_off_warning_names_the_tyre_the_run_used():
    (point,) = [w for w in _warnings(LIFTING_OFF) if "left the ground" in w]
    (radial,) = [w for w in _warnings(LIFTING_OFF, "half-mujoco") if "left the ground" in w]
    assert "the linear point tyre models contact" in point and "the radial tyre models contact" in radial


def test_the_radial_tyre_says_it_does_not_feel_the_low_ground_pressure_presets_pressure():
    """The lgp preset is the HMMWV with a larger contact area (13.8 kPa): the point tyre applies it, the radial
    tyre's footprint does not. Hand: its static load 7119 N over its 0.33 m width times the chord 2 sqrt(d (2 r - d))
    that its static deflection d = 2.27 cm cuts from the 0.4699 m circle, 0.289 m: 75 kPa, 5.4 times the lgp's 13.8 kPa
    and 1.36 times the HMMWV's 55 kPa (within the factor 2 that warns)."""
    from snowcontact import VehicleSetup
    from snowcontact.tire import radial_footprint_pressure_pa, tire_static_deflection_m

    deflection_m = tire_static_deflection_m(HMMWV, VehicleSetup())
    assert deflection_m == pytest.approx(0.0227, abs=5e-4)
    assert HMMWV.tire_radius_m == pytest.approx(0.47, abs=1e-3)
    chord_m = 2 * np.sqrt(deflection_m * (2 * HMMWV.tire_radius_m - deflection_m))
    assert HMMWV.static_load_n == pytest.approx(7119.1, abs=0.1) and HMMWV.tire_width_m == 0.33
    assert chord_m == pytest.approx(0.2885, abs=1e-3)
    assert radial_footprint_pressure_pa(HMMWV, VehicleSetup()) == pytest.approx(7119.1 / (0.33 * 0.2885), rel=5e-3)
    lgp = obstacle_scenario(vehicle("lgp"), "bump3", snow=SnowCover(0.145, 0.25), **SHORT)
    (line,) = [w for w in _warnings(lgp, "quarter-mujoco") if "does not feel" in w]
    assert "ground pressure 13.8 kPa" in line and "(74.8 kPa on rigid ground)" in line and "--tire-model point" in line
    assert not any("does not feel" in w for w in _warnings(lgp))  # the point tyre applies it
    assert not any("does not feel" in w for w in _warnings(INSIDE, "quarter-mujoco"))


def test_deep_plastic_snow_says_the_trailing_wheels_resistance_is_extrapolated():
    """[C] eq. 8 grows the rear wheel's resistance with the depth past the 37 cm it was fitted to: said where a wheel
    runs in the rut of one ahead (plastic snow, a half car), not for a quarter car or elastic snow (no rut)."""
    deep = replace(INSIDE, snow=SnowCover(0.5, 0.25, memory="plastic"))

    def depth_warning(scenario, model):
        (line,) = [w for w in _warnings(scenario, model) if "outside the 10-37 cm" in w]
        return line

    assert "trailing wheels' resistance, [C] eq. 8" in depth_warning(deep, "half-mujoco")
    assert "eq. 8" not in depth_warning(deep, "quarter")
    assert "eq. 8" not in depth_warning(replace(deep, snow=SnowCover(0.5, 0.25, memory="elastic")), "half-mujoco")


def test_describe_says_where_the_snow_leaves_the_laws_tests(capsys):
    assert main(["describe", "--snow-depth-m", "1.0", "--snow-density-gcc", "0.3"]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and "snow depth 1 m is outside" in lines[0] and "density 0.3 g/cm^3" in lines[1], lines
    assert main(["describe", "--snow-depth-m", "0.145"]) == 0
    assert capsys.readouterr().err == ""


def test_a_run_inside_the_model_has_no_warning():
    assert _warnings(INSIDE) == []
    assert _warnings(replace(INSIDE, snow=SnowCover()), "half-mujoco") == []


def test_chirp_lift_off_is_said_once_on_stderr_with_its_frequency(capsys):
    assert main(["run", "--chirp", "--chirp-duration-s", "20"]) == 0
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.startswith("snowcontact: warning: ")]
    assert len(lines) == 1 and "the wheel left the ground" in lines[0] and "Hz" in lines[0]
    assert "warning: the wheel left the ground" in captured.out
    # Under the same chirp with a gentle amplitude the wheel stays on the ground: no warning.
    assert main(["run", "--chirp", "--chirp-duration-s", "20", "--chirp-amplitude-m", "0.005"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--iso-road", "C", "--road-length-m", "1e7"], "--road-length-m"),
        (["--run-up-m", "1e6"], "--run-up-m"),
        (["--run-out-m", "1e6"], "--run-out-m"),
        (["--chirp", "--chirp-duration-s", "1e6"], "--chirp-duration-s"),
        (["--dt-s", "1e-9"], "--dt-s"),
    ],
)
def test_a_run_beyond_the_memory_budget_is_refused_before_anything_is_allocated(argv, option, capsys):
    import tracemalloc

    tracemalloc.start()
    try:
        assert main(["run", *argv]) == 2
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_bytes < 20e6  # the 1e7 m road alone would be 8 GB of samples
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"snowcontact: error: {option} = ") and "memory budget" in error and "\n" not in error


def test_a_streamed_route_is_budgeted_by_its_ground_alone_and_a_held_one_by_its_rows(capsys):
    from snowcontact.scenario import BYTES_PER_ROUTE_M, BYTES_PER_STEP, BYTES_PER_TRACK_M, MEMORY_BUDGET_BYTES

    spec = RunSpec(model="half-mujoco", iso_road="C", road_length_m=2e4)  # 20 km at 8 km/h
    held_m = MEMORY_BUDGET_BYTES / (BYTES_PER_STEP * 3.6 / (8.0 * spec.dt_s) + BYTES_PER_TRACK_M)
    assert 5e3 < held_m < 2e4  # held whole, 20 km of rows would not fit; streamed, its road does
    with pytest.raises(ParameterError, match=r"road_length_m = 20000.0 .*memory budget"):
        spec.scenario()
    assert spec.scenario(outputs="streamed").distance_m == 2e4 + spec.run_up_m
    longest_m = MEMORY_BUDGET_BYTES / BYTES_PER_ROUTE_M - spec.run_up_m
    too_long = replace(spec, road_length_m=2e6)
    longest = re.escape(f"{longest_m:.4g}")
    with pytest.raises(ParameterError, match=rf"a route of at most {longest} m within .* of a streamed run"):
        too_long.scenario(outputs="streamed")
    for held in (replace(spec, model="quarter"), replace(spec, ground_contact="native")):
        with pytest.raises(ParameterError, match="memory budget"):  # the analytic run, native contact's track
            held.scenario(outputs="streamed")
    with pytest.raises(ParameterError, match="memory budget"):  # simulate holds the run whole
        simulate(spec.scenario(outputs="streamed"), "half-mujoco")
    from snowcontact.sweep import build_grid

    assert len(build_grid(spec, {"speed_kmh": [8.0, 10.0]})) == 2  # sweep cases are tallies: streamed
    # A recording holds the run whole: refused at once, with the option that sets its length.
    assert main(["run", "--model", "half-mujoco", "--iso-road", "C", "--road-length-m", "2e4", "--rrd", "x.rrd"]) == 2
    assert "--road-length-m = " in capsys.readouterr().err


def test_the_bounce_period_is_the_body_on_spring_and_tyre_in_series():
    """1 / f_s stretched by sqrt(1 + k_s / k_u): the report's 1.74 Hz body on its 339 kN/m tyre."""
    corner = HMMWV
    stretch = np.sqrt(1 + corner.spring_stiffness_n_per_m / corner.tire_stiffness_n_per_m)
    assert corner.bounce_period_s == pytest.approx(stretch / corner.sprung_frequency_hz, rel=1e-12)
    assert 0.6 < corner.bounce_period_s < 0.7
