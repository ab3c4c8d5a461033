"""Passes over the same snow: a vehicle driving a stretch again, or a convoy whose vehicles drive offset.

The snow remembers each pass in a ``SnowField`` of 2 mm by 2 cm nodes over the lane. A second pass in the
first's ruts stands in them (its load presses them no deeper) and compacts nothing more, so its
compaction resistance vanishes and it meets the rut's (CRREL 95-7, eq. 8: the next wheels through); a pass a
tyre width or more aside meets virgin snow and compacts as the first did; half a tyre width aside, it compacts
part of the way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.cli import main
from snowcontact.params import HMMWV_TRACK_WIDTH_M, ROLLING_RESISTANCE_COEFFICIENT, TRAILING_RESISTANCE_COEFFICIENTS
from snowcontact.runs import simulate_passes

HMMWV = vehicle("hmmwv")
FLAT_SNOW = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, memory="plastic"), run_up_m=2.0, run_out_m=2.0)


def _steady(result, name: str) -> float:
    """Mean of a front-wheel series on the flat snow, clear of the start."""
    steady = (result.x_m > 1.0) & (result.x_m < 3.0)
    return float(np.mean(result.front[name][steady]))


def _compaction_n(result, rut_coefficient: float = 0.0) -> float:
    """The front wheel's steady resistance less its rolling resistance and the rut's, ``rut_coefficient`` of its
    load (14.5 cm of snow: a depth ratio of 1)."""
    front = result.front
    steady = (result.x_m > 1.0) & (result.x_m < 3.0)
    beyond = ROLLING_RESISTANCE_COEFFICIENT + rut_coefficient
    return float(np.mean((front["motion_resistance_n"] - beyond * front["normal_force_n"])[steady]))


@pytest.mark.parametrize(("model", "wheel_through"), [("quarter-mujoco", 2), ("full-mujoco", 3)])
def test_a_second_pass_in_the_ruts_compacts_nothing_more_and_one_aside_meets_virgin_snow(model, wheel_through):
    """The second pass's front wheel is the second wheel through the snow for the quarter-car, the third for the
    full car (its rear wheels went before): CRREL's 0.0475 and 0.0246 of its load."""
    setup = VehicleSetup.as_in_report()
    rut_coefficient = TRAILING_RESISTANCE_COEFFICIENTS[wheel_through - 2]
    first, again = simulate_passes(FLAT_SNOW, model, 2, 0.0, setup=setup)
    assert _compaction_n(first) > 100.0  # Bekker's compaction of 14.5 cm of fresh snow
    assert abs(_compaction_n(again, rut_coefficient)) < 1e-6 * _compaction_n(first)
    assert _steady(again, "sinkage_m") == pytest.approx(_steady(first, "sinkage_m"), abs=1e-6)  # in the rut
    _, aside = simulate_passes(FLAT_SNOW, model, 2, HMMWV.tire_width_m + 0.02, setup=setup)
    assert _compaction_n(aside) == pytest.approx(_compaction_n(first), rel=1e-9)
    _, half = simulate_passes(FLAT_SNOW, model, 2, HMMWV.tire_width_m / 2, setup=setup)
    assert 0.0 < _compaction_n(half, rut_coefficient) < _compaction_n(first)


def test_a_second_pass_in_a_rutmemory_or_on_a_field_by_hand_meets_the_ruts_as_simulate_passes_does():
    """Each MuJoCo run counts its wheels through the snow it pressed (a RutMemory's or a SnowField's): the README's
    second ``simulate(..., rut=rut)`` and a hand loop over a field charge the second pass's front wheel the third
    wheel's 0.0246 of its load, as ``simulate_passes`` does (they charged it the rolling resistance alone, and its
    rear wheel the second wheel's term again)."""
    from snowcontact import RutMemory, SnowField, simulate

    setup = VehicleSetup.as_in_report()
    _, by_passes = simulate_passes(FLAT_SNOW, "half-mujoco", 2, 0.0, setup=setup)
    rut = RutMemory(-5.0, 10.0)
    field = SnowField(FLAT_SNOW, -6.0, 9.0, half_width_m=0.6)
    for _ in range(2):
        in_rut = simulate(FLAT_SNOW, "half-mujoco", rut=rut, setup=setup)
        on_field = simulate(FLAT_SNOW, "half-mujoco", field=field, setup=setup)
    assert rut.wheels_through == field.wheels_through == 4
    assert abs(_compaction_n(by_passes, TRAILING_RESISTANCE_COEFFICIENTS[1])) < 1e-6  # the third wheel's term
    inside = by_passes.x_m < by_passes.x_m[-1] - 0.01  # the last rows read the field ahead of the first's end
    for again in (in_rut, on_field):
        for wheel in ("front", "rear"):
            np.testing.assert_allclose(  # a rut and a field's strips agree to 1e-7 of the force (test_recording)
                again.wheels[wheel]["motion_resistance_n"][inside],
                by_passes.wheels[wheel]["motion_resistance_n"][inside],
                rtol=1e-6,
            )


def test_a_rut_that_does_not_cover_the_run_is_refused_naming_both_spans():
    from snowcontact import ParameterError, RutMemory, simulate

    with pytest.raises(ParameterError, match=r"rut = 'x in \[2, 4\] m' is invalid: valid range is covering the run's"):
        simulate(FLAT_SNOW, "half-mujoco", rut=RutMemory(2.0, 4.0))
    for start_m, end_m in ((math.nan, 1.0), (5.0, -5.0), (0.0, 1e9)):
        with pytest.raises(ParameterError, match=r"start_m|end_m"):
            RutMemory(start_m, end_m)


def test_a_pass_half_over_old_ruts_compacts_only_the_strips_on_virgin_snow():
    """Half a tyre width aside, the second pass sinks as deep as the first (the same load, and the mean rut under
    it shallower than that): the strips it shares with the first pass's rut are pressed to that depth already and
    compact nothing, the others are virgin and compact as the first pass did, each from its own level. So its
    compaction is the first's times the share of its strips on virgin snow (the mean rut would give more)."""
    from snowcontact.runs import lane_field

    offset_m = HMMWV.tire_width_m / 2
    first, half = simulate_passes(FLAT_SNOW, "quarter-mujoco", 2, offset_m, setup=VehicleSetup.as_in_report())
    field = lane_field(FLAT_SNOW, "quarter-mujoco", 2, offset_m)
    under_first = set(range(*field.rows_under(0.0, HMMWV.tire_width_m).indices(field.y_m.size)))
    under_second = set(range(*field.rows_under(offset_m, HMMWV.tire_width_m).indices(field.y_m.size)))
    virgin_share = len(under_second - under_first) / len(under_second)
    assert 0.4 < virgin_share < 0.6
    ratio = _compaction_n(half, TRAILING_RESISTANCE_COEFFICIENTS[0]) / _compaction_n(first)
    assert ratio == pytest.approx(virgin_share, rel=1e-9)


def test_the_radial_tyre_half_over_old_ruts_compacts_only_the_strips_on_virgin_snow():
    """The default radial tyre at constant speed, half a tyre width aside: its rays' columns reach the first
    pass's strips at their rut and compact only the virgin strips, each from its own level, so its rays push
    back the first pass's compaction times the share of its strips on virgin snow, and so does the Bekker
    compaction it reports, read ahead of its leading column. (The mean rut across the width made each pressed
    column read deeper than it was pressed: 4 % of the first pass's, not half.)"""
    from snowcontact.runs import lane_field

    setup = VehicleSetup("radial", "normal", "constant-speed")
    offset_m = HMMWV.tire_width_m / 2
    first, half = simulate_passes(FLAT_SNOW, "quarter-mujoco", 2, offset_m, setup=setup)
    field = lane_field(FLAT_SNOW, "quarter-mujoco", 2, offset_m)
    under_first = set(range(*field.rows_under(0.0, HMMWV.tire_width_m).indices(field.y_m.size)))
    under_second = set(range(*field.rows_under(offset_m, HMMWV.tire_width_m).indices(field.y_m.size)))
    virgin_share = len(under_second - under_first) / len(under_second)
    rays_first, rays_half = (-_steady(result, "longitudinal_force_n") for result in (first, half))
    assert rays_first > 200.0  # the first pass's compaction of 14.5 cm of fresh snow
    assert rays_half / rays_first == pytest.approx(virgin_share, rel=0.05)
    assert _steady(half, "sinkage_m") == pytest.approx(_steady(first, "sinkage_m"), abs=1e-4)
    # The reported resistance's Bekker compaction, each strip from its own level, agrees.
    reported = _compaction_n(half, TRAILING_RESISTANCE_COEFFICIENTS[0]) / _compaction_n(first)
    assert reported == pytest.approx(virgin_share, rel=0.02)


def test_passes_refuse_snow_without_memory_and_the_cli_writes_a_pass_column(tmp_path, capsys):
    elastic = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, memory="elastic"), run_up_m=1.0, run_out_m=1.0)
    with pytest.raises(ValueError, match="snow_memory"):
        simulate_passes(elastic, "quarter-mujoco", 2)
    out = tmp_path / "convoy.csv"
    argv = ["run", "--model", "quarter-mujoco", "--obstacle", "flat", "--snow-depth-m", "0.145", "--quiet"]
    argv += ["--run-up-m", "1", "--run-out-m", "1", "--convoy-offset-m", "0.4", "--out", str(out)]
    assert main([*argv, "--passes", "2"]) == 0
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert set(table["pass"]) == {1.0, 2.0}
    assert main(argv) == 2  # an offset needs --passes >= 2
    assert main([*argv[:-4], "--convoy-offset-m", "nan", "--passes", "2"]) == 2
    assert "--convoy-offset-m = nan" in capsys.readouterr().err


@pytest.mark.parametrize("setup", [VehicleSetup.as_in_report(), VehicleSetup()], ids=["point", "radial"])
def test_a_pass_half_over_old_ruts_presses_the_field_as_the_python_reference_does(setup):
    from snowcontact import SnowField, simulate

    snow = SnowCover(0.145, memory="plastic")
    short = obstacle_scenario(HMMWV, "flat", 30.0, snow=snow, run_up_m=0.5, run_out_m=0.5)
    fields = {}
    for backend in ("compiled", "python"):
        field = SnowField(short, -6.0, 7.0, half_width_m=0.6)
        runs = [
            simulate(short, "half-mujoco", backend=backend, setup=setup, field=field, lateral_offset_m=y)
            for y in (0.0, HMMWV.tire_width_m / 2)
        ]
        fields[backend] = (field, runs)
    (compiled, compiled_runs), (python, python_runs) = fields["compiled"], fields["python"]
    np.testing.assert_allclose(compiled.sinkage_m, python.sinkage_m, rtol=0, atol=1e-12)
    for one, other in zip(compiled_runs, python_runs, strict=True):
        for wheel in ("front", "rear"):
            for name in ("normal_force_n", "sinkage_m", "motion_resistance_n"):
                np.testing.assert_allclose(one.wheels[wheel][name], other.wheels[wheel][name], rtol=1e-12, atol=1e-9)
    # Under the first pass only, under both and under the second only: three depths across the lane.
    along = (compiled.x_m > 0.2) & (compiled.x_m < 0.8)
    depth = compiled.sinkage_m[:, along].mean(axis=1)
    half = HMMWV.tire_width_m / 2
    first_only = (compiled.y_m < 0) & (compiled.y_m > -half)
    second_only = (compiled.y_m > half) & (compiled.y_m < 2 * half)
    both = (compiled.y_m > 0) & (compiled.y_m < half)
    assert np.all(depth[np.abs(compiled.y_m) > 2 * half + 0.01] == 0.0)  # beyond both footprints: virgin
    assert np.all(depth[first_only] > 0.0) and np.all(depth[second_only] > 0.0)
    assert np.all(depth[both] >= depth[first_only].max() - 1e-12)  # pressed twice, at least as deep


def test_the_full_cars_tracks_press_their_own_strips_symmetrically():
    from snowcontact import SnowField, simulate

    short = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5)
    field = SnowField(short, -6.0, 7.0, half_width_m=1.2)
    simulate(short, "full-mujoco", setup=VehicleSetup.as_in_report(), field=field)
    pressed = field.sinkage_m.max(axis=1) > 0.0
    half_track, half_tire = HMMWV_TRACK_WIDTH_M / 2, HMMWV.tire_width_m / 2
    np.testing.assert_array_equal(pressed, np.abs(np.abs(field.y_m) - half_track) <= half_tire + 1e-9)
    np.testing.assert_allclose(field.sinkage_m, field.sinkage_m[::-1], rtol=0, atol=1e-12)  # left = right


def test_a_run_on_a_field_keeps_frames_whose_ruts_only_deepen_up_to_the_final_field():
    from snowcontact import SnowField, simulate
    from snowcontact.multibody.results import FRAME_NODE_STRIDE
    from snowcontact.runs import lane_field

    short = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5)
    field = lane_field(short, "half-mujoco")
    result = simulate(short, "half-mujoco", setup=VehicleSetup.as_in_report(), field=field, frame_interval_s=0.1)
    frames = result.snow_field
    assert frames.time_s[0] == result.time_s[0] and frames.time_s[-1] == result.time_s[-1]
    # A frame at the start, then one at the last row of each block of 0.1 s (the last block may be shorter).
    np.testing.assert_allclose(np.diff(frames.time_s)[1:-1], 0.1, atol=1e-9)
    rut = frames.initial_level_m - frames.level_m  # (frames, strips, nodes)
    assert np.all(np.diff(rut, axis=0) >= -1e-15)  # plastic snow: a rut never springs back
    assert rut[0][:, frames.x_m > 0.3].max() == 0.0  # before the run: virgin ahead of the wheels
    np.testing.assert_array_equal(frames.final_level_m, field.level_m[:, ::FRAME_NODE_STRIDE])
    virgin = field.initial_level_m.copy()
    frames.initial_level_m[:] += 1.0  # the frames are the result's own: the field the next pass meets is unchanged
    np.testing.assert_array_equal(field.initial_level_m, virgin)
    with pytest.raises(ValueError, match="frame_interval_s"):
        simulate(short, "half-mujoco", setup=VehicleSetup.as_in_report(), frame_interval_s=0.1)  # no field
    brief = obstacle_scenario(HMMWV, "flat", 30.0, snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5)
    for every_s in (brief.dt_s, 1e-9):  # a frame every step, the start's once
        field = SnowField(brief, -1.5, 2.5, half_width_m=0.2)
        often = simulate(
            brief, "quarter-mujoco", setup=VehicleSetup.as_in_report(), field=field, frame_interval_s=every_s
        )
        np.testing.assert_array_equal(often.snow_field.time_s, often.time_s)


def test_a_recording_of_a_plastic_run_shows_the_snow_field(tmp_path, capsys):
    path = tmp_path / "field.rrd"
    argv = ["run", "--model", "half-mujoco", "--obstacle", "bump1", "--snow-depth-m", "0.145", "--quiet"]
    argv += ["--run-up-m", "0.5", "--run-out-m", "0.5", "--tire-model", "point", "--rrd", str(path)]
    assert main(argv) == 0
    import rerun.chunk as rc

    entities = {chunk.entity_path for chunk in rc.RrdReader(path).store().stream()}
    assert "/world/snow_field" in entities and not any(e.startswith("/world/rut") for e in entities)
    assert main([*argv[:-1], str(tmp_path / "elastic.rrd"), "--snow-memory", "elastic"]) == 0
    entities = {chunk.entity_path for chunk in rc.RrdReader(tmp_path / "elastic.rrd").store().stream()}
    assert "/world/snow_field" not in entities  # no memory, no field


def test_a_recording_of_passes_holds_each_pass_and_the_field_with_the_ruts_of_those_before(tmp_path, capsys):
    import rerun.chunk as rc

    from snowcontact.runs import simulate_passes

    path = tmp_path / "convoy.rrd"
    argv = ["run", "--model", "half-mujoco", "--obstacle", "flat", "--snow-depth-m", "0.145", "--quiet"]
    argv += ["--run-up-m", "0.5", "--run-out-m", "0.5", "--tire-model", "point", "--passes", "2"]
    assert main([*argv, "--convoy-offset-m", "0.2", "--rrd", str(path)]) == 0
    entities = {chunk.entity_path for chunk in rc.RrdReader(path).store().stream()}
    assert "/world/snow_field" in entities
    assert any("pass_1" in e for e in entities) and any("pass_2" in e for e in entities)
    assert main([*argv, "--model", "quarter", "--rrd", str(tmp_path / "q.rrd")]) == 2  # no field to record
    assert "model" in capsys.readouterr().err
    # The second pass's first frame is the snow the first left (its own run-in behind x = 0 pressed).
    scenario = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5)
    first, second = simulate_passes(
        scenario, "half-mujoco", 2, 0.2, setup=VehicleSetup.as_in_report(), frame_interval_s=0.1
    )
    ahead = second.snow_field.x_m > 0.1
    np.testing.assert_array_equal(second.snow_field.level_m[0][:, ahead], first.snow_field.final_level_m[:, ahead])
    assert np.any(second.snow_field.final_level_m < first.snow_field.final_level_m)  # and its own ruts beside them


def test_the_full_car_on_a_field_presses_it_as_the_python_reference_does():
    from snowcontact import SnowField, simulate

    scenario = obstacle_scenario(HMMWV, "bump1", 30.0, snow=SnowCover(0.145, memory="plastic"), obstacle_side="left",
                                 run_up_m=0.5, run_out_m=0.5)  # fmt: skip
    fields = {}
    for backend in ("compiled", "python"):
        fields[backend] = field = SnowField(scenario, -5.0, 6.0, half_width_m=1.3)
        for offset_m in (0.0, 0.1):  # the second pass half in the first one's ruts
            simulate(scenario, "full-mujoco", backend=backend, setup=VehicleSetup.as_in_report(), field=field,
                     lateral_offset_m=offset_m)  # fmt: skip
    np.testing.assert_allclose(fields["compiled"].sinkage_m, fields["python"].sinkage_m, rtol=0, atol=1e-12)
    assert fields["compiled"].sinkage_m.max() > 0.05


def test_a_field_whose_nodes_fall_on_the_run_ins_end_is_met_as_virgin_snow_from_the_first_row():
    """A field laid from x = -5 m has a node at x = 0, where the front wheel's run-in rut ends; the half-car's front
    wheel starts a fraction of a millimetre behind it (the body's static pitch). The point tyre reads the strips
    two nodes ahead, so from the first row on it compacts virgin snow as it does over a plain rut."""
    from snowcontact import SnowField, simulate

    short = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5)
    field = SnowField(short, -5.0, 7.0, half_width_m=0.6)
    on_field = simulate(short, "half-mujoco", setup=VehicleSetup.as_in_report(), field=field)
    plain = simulate(short, "half-mujoco", setup=VehicleSetup.as_in_report())
    assert on_field.x_m[0] < 0.0
    first_n = float(plain.front["motion_resistance_n"][0])
    assert first_n > 300.0  # rolling and Bekker's compaction of 14.5 cm of virgin snow
    assert float(on_field.front["motion_resistance_n"][0]) == pytest.approx(first_n, rel=1e-9)
