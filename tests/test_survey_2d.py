"""Terrain files with a y_m column (2-D surveys) and the one-track scenario along a lateral position."""

import csv
import re
from dataclasses import replace

import numpy as np
import pytest

from snowcontact import CircularBump, ParameterError, RunSpec, obstacle_scenario, road_scenario, vehicle
from snowcontact.cli import main
from snowcontact.params import HMMWV_TRACK_WIDTH_M
from snowcontact.scenario import TRACK_Y_M, survey_scenario
from snowcontact.terrain import FlatGround, SurveyedField, SurveyedTerrain, read_terrain_file

HMMWV = vehicle("hmmwv")
POINT_TYRE = dict(tire_model="point", contact_force="vertical", drive="constant-speed")
"""The report's tyre at constant speed: the cheapest full-car runs."""


def _write(path, lines, density=False):
    """A 2-D terrain file: ``lines`` maps y to (x, ground, depth[, density]); rows interleaved across lines."""
    header = ["y_m", "x_m", "ground_m", "snow_depth_m", *(["snow_density_gcc"] if density else [])]
    rows = []
    for y, columns in lines.items():
        rows += [[y, *values] for values in zip(*(c.tolist() for c in columns), strict=True)]
    rows.sort(key=lambda row: row[1])  # by x: the lines' rows alternate in the file
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([[repr(float(v)) for v in row] for row in rows])
    return path


def _write_1d(path, line: SurveyedTerrain):
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["x_m", "ground_m", "snow_depth_m"])
        for row in zip(line.x_m.tolist(), line.ground_m.tolist(), line.snow_depth_m.tolist(), strict=True):
            writer.writerow([repr(v) for v in row])
    return path


# -- reading ---------------------------------------------------------------------------------------


def test_a_2d_file_round_trips_its_lines_in_y_order(tmp_path):
    x_a, x_b = np.array([0.0, 0.4, 0.8]), np.array([-0.1, 0.3, 0.7, 1.0])
    lines = {
        0.4: (x_a, np.array([0.0, 0.01, 0.02]), np.array([0.1, 0.12, 0.14]), np.array([0.2, 0.21, 0.22])),
        -0.1: (x_b, np.array([0.03, 0.0, -0.01, 0.0]), np.array([0.0, 0.05, 0.1, 0.2]), np.full(4, 0.25)),
    }
    field = read_terrain_file(_write(tmp_path / "field.csv", lines, density=True))
    assert isinstance(field, SurveyedField)
    np.testing.assert_array_equal(field.y_m, [-0.1, 0.4])
    for y, line in zip((-0.1, 0.4), field.lines, strict=True):
        read = (line.x_m, line.ground_m, line.snow_depth_m, line.snow_density_gcc)
        for values, written in zip(read, lines[y], strict=True):
            np.testing.assert_array_equal(values, written)


def test_the_readme_example_is_a_2d_survey(tmp_path):
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    (example,) = re.findall(r"```csv\n(.*?)```", readme, re.S)
    path = tmp_path / "example.csv"
    path.write_text(example)
    field = read_terrain_file(path)
    np.testing.assert_array_equal(field.y_m, [-0.5, 0.0, 0.5])
    assert field.at_y(TRACK_Y_M) is field.lines[-1] and field.lines[-1].ground_m[-1] == 0.03


def test_a_file_without_y_is_one_line_as_before(tmp_path):
    path = tmp_path / "line.csv"
    path.write_text("x_m,ground_m,snow_depth_m\n0,0,0.1\n0.5,0.02,0.1\n")
    line = read_terrain_file(path)
    assert type(line) is SurveyedTerrain and line.snow_density_gcc is None
    np.testing.assert_array_equal(line.ground_m, [0.0, 0.02])


HEADER = "y_m,x_m,ground_m,snow_depth_m"
BAD_2D = [
    (f"{HEADER}\n0,0,0,0.1\n0.3,0,0,0.1\n0,0.2,0,0.1\n0.3,0.2,0,0.1\n0,0.1,0,0.1\n", ":6", "increasing"),
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0,0.1\n", "'", "at least 2 distinct y_m"),  # no one line to name
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0,0.1\n0.6,0,0,0.1\n0.6,0.2,0,0.1\n", ":4", "0.5 m apart in y_m"),
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0,0.1\n0.3,0,0,0.1\n", ":4", "at least 2 rows at y_m = 0.3"),
    (f"{HEADER}\n0,0,0,0.1\nnan,0.2,0,0.1\n", ":3", "finite number in y_m"),
    (f"{HEADER}\n0,0,0,0.1\n,0.2,0,0.1\n", ":3", "a number in column y_m"),
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0,0.1\n0.3,0,0,0.1\n0.3,0.7,0,0.1\n", ":5", "0.5 m apart"),
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0,-0.1\n0.3,0,0,0.1\n0.3,0.2,0,0.1\n", ":3", "a depth in [0, 10] m"),
    (
        f"{HEADER},snow_density_gcc\n0,0,0,0.1,0.2\n0,0.2,0,0.1,0.2\n0.3,0,0,0.1,\n0.3,0.2,0,0.1,\n",
        ":4",
        "every survey line or on none",
    ),
    (
        f"{HEADER},snow_density_gcc\n0,0,0,0.1,0.2\n0,0.2,0,0.1,\n0.3,0,0,0.1,0.2\n0.3,0.2,0,0.1,0.2\n",
        ":3",
        "density at every point or none",
    ),
    (
        f"{HEADER},snow_density_gcc\n0,0,0,0.1,0.2\n0,0.2,0,0.1,nan\n0.3,0,0,0.1,0.2\n0.3,0.2,0,0.1,0.2\n",
        ":3",
        "a density in [0.01, 0.917) g/cm^3",
    ),
    (f"{HEADER}\n0,0,0,0.1\n0,0.2,0\n", ":3", "a number in column snow_depth_m"),  # a short row
]


@pytest.mark.parametrize(("text", "where", "said"), BAD_2D)
def test_bad_2d_terrain_files_are_one_line_errors(tmp_path, capsys, text, where, said):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ParameterError, match="terrain_file") as raised:
        read_terrain_file(path)
    assert f"bad.csv{where}" in str(raised.value) and said in str(raised.value)
    assert main(["run", "--terrain-file", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("snowcontact: error: --terrain-file") and "\n" not in error and said in error
    assert "Traceback" not in error


def test_a_density_too_high_on_an_outer_line_is_refused(tmp_path):
    # The centre line is fine (0.2 < 0.5, the CRREL final density at 55 kPa); the line at y = 0.5 is not.
    x = np.array([0.0, 0.5, 1.0])
    lines = {
        0.0: (x, np.zeros(3), np.full(3, 0.1), np.full(3, 0.2)),
        0.5: (x, np.zeros(3), np.full(3, 0.1), np.array([0.2, 0.6, 0.2])),
    }
    field = read_terrain_file(_write(tmp_path / "dense.csv", lines, density=True))
    with pytest.raises(ParameterError, match=r"x_m = 0.5, y_m = 0.5.*snow_density_gcc"):
        survey_scenario(HMMWV, field)


def test_a_2d_survey_runs_to_the_last_x_every_line_reaches(tmp_path):
    lines = {
        0.0: (np.array([-0.5, 0.0, 0.5, 1.0, 1.5]), np.zeros(5), np.full(5, 0.1)),
        0.5: (np.array([0.0, 0.5, 1.0]), np.zeros(3), np.full(3, 0.3)),
    }
    scenario = survey_scenario(HMMWV, read_terrain_file(_write(tmp_path / "ragged.csv", lines)))
    assert scenario.distance_m == 1.0
    assert scenario.snow.depth_m == 0.3  # the deepest point of any line
    short = {0.0: lines[0.0], 0.5: (np.array([0.2, 0.5, 1.0]), np.zeros(3), np.full(3, 0.3))}
    with pytest.raises(ParameterError, match="on every line"):
        survey_scenario(HMMWV, read_terrain_file(_write(tmp_path / "short.csv", short)))


# -- the survey at a lateral position -----------------------------------------------------------------


def _hand_field() -> SurveyedField:
    below = SurveyedTerrain(np.array([0.0, 1.0]), np.array([0.0, 0.2]), np.array([0.1, 0.1]))
    above = SurveyedTerrain(np.array([0.0, 0.5, 1.0]), np.full(3, 0.1), np.array([0.3, 0.3, 0.2]))
    return SurveyedField(np.array([0.0, 0.5]), (below, above))


def test_at_y_is_the_line_on_a_line_linear_between_and_held_outside():
    field = _hand_field()
    assert field.at_y(0.0) is field.lines[0] and field.at_y(0.5) is field.lines[1]
    assert field.at_y(-3.0) is field.lines[0] and field.at_y(2.0) is field.lines[1]
    # Hand, y = 0.2: weight 0.2 / 0.5 = 0.4 towards the line at 0.5, on the union x = 0, 0.5, 1. The line at
    # y = 0 is 0, 0.1, 0.2 there (its midpoint interpolated), so ground = 0 + 0.4 (0.1 - 0) = 0.04,
    # 0.1 + 0.4 (0.1 - 0.1) = 0.1, 0.2 + 0.4 (0.1 - 0.2) = 0.16; depth 0.1 + 0.4 (0.3 - 0.1) = 0.18, 0.18,
    # 0.1 + 0.4 (0.2 - 0.1) = 0.14.
    line = field.at_y(0.2)
    np.testing.assert_array_equal(line.x_m, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(line.ground_m, [0.04, 0.1, 0.16], rtol=0, atol=1e-15)
    np.testing.assert_allclose(line.snow_depth_m, [0.18, 0.18, 0.14], rtol=0, atol=1e-15)
    assert line.snow_density_gcc is None
    # Linear in y at a fixed x: the midpoint of the lines is the mean of their values.
    np.testing.assert_allclose(field.at_y(0.25).elevation_m([1.0]), [0.15], rtol=0, atol=1e-15)


def test_a_field_behaves_as_its_centre_line():
    field = SurveyedField(np.array([-0.25, 0.25]), _hand_field().lines)
    centre = field.at_y(0.0)
    x = np.linspace(-0.5, 1.5, 41)
    np.testing.assert_array_equal(field.elevation_m(x), centre.elevation_m(x))
    np.testing.assert_array_equal(field.depth_m(x), centre.depth_m(x))
    np.testing.assert_array_equal(field.x_m, centre.x_m)
    np.testing.assert_allclose(field.elevation_m([1.0]), [0.15], rtol=0, atol=1e-15)  # halfway between the lines
    with pytest.raises(ParameterError, match="y_m"):
        SurveyedField(np.array([0.5, 0.0]), field.lines)


def test_scenario_at_y_of_a_one_sided_bump_and_an_iso_road():
    left = obstacle_scenario(HMMWV, "bump1", obstacle_side="left")
    right = obstacle_scenario(HMMWV, "bump1", obstacle_side="right")
    for y in (0.1, TRACK_Y_M, 5.0):
        assert left.at_y(y) is left and right.at_y(-y) is right
        assert isinstance(left.at_y(-y).ground, FlatGround) and isinstance(right.at_y(y).ground, FlatGround)
    # On the boundary between the tracks the bump belongs to neither side.
    assert isinstance(left.at_y(0.0).ground, FlatGround) and isinstance(right.at_y(0.0).ground, FlatGround)
    assert left.at_y(-0.1).obstacle_side == "both"
    road = road_scenario(HMMWV, "C", 10.0, seed=3)
    assert road.at_y(0.0) is road and road.at_y(0.4) is road
    assert road.at_y(-0.4).ground is road.right_ground and road.at_y(-0.4).right_ground is None
    across = obstacle_scenario(HMMWV, "bump1")
    assert across.at_y(-1.0) is across and across.at_y(1.0) is across
    assert TRACK_Y_M == HMMWV_TRACK_WIDTH_M / 2
    for scenario in (left, right, road):
        for side, y in (("left", TRACK_Y_M), ("right", -TRACK_Y_M)):
            track, line = scenario.on_side(side), scenario.at_y(y)
            assert track.ground is line.ground or track.ground == line.ground == FlatGround()
            assert track.obstacle_side == line.obstacle_side
    assert left.on_side("both") is left  # the one track of a model that takes no one-sided bump


def test_on_side_of_a_field_is_its_line_at_each_track(tmp_path):
    x = np.array([0.0, 0.5, 1.0])
    lines = {y: (x, np.full(3, 0.01 * i), np.full(3, 0.1)) for i, y in enumerate((-1.0, -0.5, 0.0, 0.5, 1.0))}
    scenario = survey_scenario(HMMWV, read_terrain_file(_write(tmp_path / "steps.csv", lines)))
    # Hand: ground 0.01 per line step of 0.5 m is 0.02 per m of y, 0.02 at y = 0: 0.02 + 0.02 y at 0.91 m.
    for side, y in (("left", 0.91), ("right", -0.91), ("both", 0.0)):
        np.testing.assert_allclose(scenario.on_side(side).ground.ground_m, 0.02 + 0.02 * y, rtol=0, atol=1e-15)
    assert isinstance(scenario.on_side("both").ground, SurveyedTerrain)


# -- runs -----------------------------------------------------------------------------------------------

X = np.round(np.arange(0.0, 2.8001, 0.01), 10)
BUMP = CircularBump(0.0762, 0.305, 1.0).elevation_m(X)
"""Bump 1 at x = 1 m, sampled every centimetre."""
DEPTH = np.full(X.size, 0.145)


def _survey_spec(path, model="full-mujoco") -> RunSpec:
    return RunSpec(model=model, terrain_file=str(path), snow_memory="plastic", **POINT_TYRE)


def test_a_2d_file_of_equal_lines_gives_the_1d_run(tmp_path):
    line = SurveyedTerrain(X, BUMP, DEPTH)
    one = _write_1d(tmp_path / "line.csv", line)
    # The tracks at +-0.91 m lie between the lines at 0.5 and 1 m: the blend of equal lines is the line itself.
    two = _write(tmp_path / "field.csv", {y: (X, BUMP, DEPTH) for y in (-1.0, -0.5, 0.0, 0.5, 1.0)})
    a, b = _survey_spec(one).simulate().columns(), _survey_spec(two).simulate().columns()
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=1e-12, err_msg=name)


def test_raised_ground_under_the_left_line_rolls_the_car_as_a_left_bump(tmp_path):
    """As a bump under the left track (tests/test_full_car.py): the left wheels climb first and push the left of
    the body up, a positive roll (about +x, +y to the left); the right wheels stay on the flat lines."""
    flat = np.zeros(X.size)
    left = {y: (X, BUMP if y > 0.0 else flat, DEPTH) for y in (-1.0, -0.5, 0.0, 0.5, 1.0)}
    result = _survey_spec(_write(tmp_path / "left.csv", left)).simulate()
    roll = result.body["roll_rad"]
    first = np.argmax(np.abs(roll) > 1e-4)  # the first clear response
    assert roll[first] > 0.0
    assert np.max(roll) > 1e-2 and np.max(roll) > -np.min(roll)
    np.testing.assert_array_equal(result.wheels["front_right"]["ground_m"], 0.0)
    assert np.max(result.wheels["front_left"]["ground_m"]) == pytest.approx(0.0762, rel=1e-3)
    # Mirrored lines (a lower bump on the outer lines than on the inner ones, flat along the centre): each track
    # meets the same blend of its side's lines, and the body does not roll.
    lower = 0.6 * BUMP
    mirrored = {y: (X, flat if y == 0.0 else lower if abs(y) == 1.0 else BUMP, DEPTH) for y in left}
    symmetric = _survey_spec(_write(tmp_path / "mirrored.csv", mirrored)).simulate()
    assert np.max(symmetric.wheels["front_left"]["ground_m"]) == pytest.approx(0.0762 * (1 - 0.4 * 0.82), rel=1e-3)
    assert np.max(np.abs(symmetric.body["roll_rad"])) < 1e-9


@pytest.mark.parametrize("model", ["quarter", "half-mujoco"])
def test_one_track_models_run_along_the_centre_line(tmp_path, capsys, model):
    # Lines at +-0.25 m: y = 0 is their mean, which the 1-D file holds.
    lines = {-0.25: (X, BUMP, DEPTH), 0.25: (X, 0.5 * BUMP, np.full(X.size, 0.3))}
    two = _write(tmp_path / "field.csv", lines)
    one = _write_1d(tmp_path / "centre.csv", read_terrain_file(two).at_y(0.0))
    spec = RunSpec(terrain_file=str(two)) if model == "quarter" else _survey_spec(two, model)
    a, b = replace(spec, terrain_file=str(one)).simulate().columns(), spec.simulate().columns()
    for name in a:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    ground = a["ground_m" if model == "quarter" else "front_ground_m"]
    assert np.max(ground) == pytest.approx(0.75 * 0.0762, rel=1e-3)
    if model != "quarter":
        return
    # The summary names the centre line's snow (0.145-0.3 m: its depth is 0.2225 m), not the lines'.
    assert main(["run", "--terrain-file", str(two), "--quiet"]) == 0
    assert "surveyed snow up to 0.2225 m" in capsys.readouterr().out


def test_summary_and_warnings_describe_the_snow_of_the_lines_the_tracks_run_on(tmp_path, capsys):
    # A 0.40 m drift along the centre only: outside the 10-37 cm the CRREL law was tested on. The full car's
    # tracks (+-0.91 m, between the lines at 0.5 and 1 m) meet 0.20 m; the quarter-car, along y = 0, the drift.
    lines = {y: (X, np.zeros(X.size), np.full(X.size, 0.40 if y == 0.0 else 0.20)) for y in (-1, -0.5, 0, 0.5, 1)}
    path = str(_write(tmp_path / "drift.csv", lines))
    point_tyre = ["--tire-model", "point", "--contact-force", "vertical", "--drive", "constant-speed"]
    assert main(["run", "--model", "full-mujoco", *point_tyre, "--terrain-file", path, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "surveyed snow up to 0.2 m" in captured.out and "outside the 10-37 cm" not in captured.err
    assert main(["run", "--terrain-file", path, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "surveyed snow up to 0.4 m" in captured.out and "snow depth 0.4 m is outside the 10-37 cm" in captured.err


def test_a_convoy_vehicle_offset_across_a_2d_survey_runs_on_its_own_line(tmp_path):
    from snowcontact import SnowCover, VehicleSetup, simulate
    from snowcontact.runs import simulate_passes

    x = np.arange(0.0, 3.01, 0.25)
    lines = {y: (x, np.zeros_like(x), np.full_like(x, 0.10 + 0.4 * max(y, 0.0))) for y in (-0.4, 0.0, 0.4, 0.8)}
    field = read_terrain_file(_write(tmp_path / "drift.csv", lines))  # the snow deepens to the left
    scenario = survey_scenario(HMMWV, field, snow=SnowCover(0.1, memory="plastic"))
    setup = VehicleSetup.as_in_report()
    first, aside = simulate_passes(scenario, "quarter-mujoco", 2, 0.8, setup=setup)
    on_its_line = simulate(scenario.at_y(0.8), "quarter-mujoco", setup=setup)
    # To round-off: the field's nodes lie elsewhere along x than the one-track run's own rut's.
    for name in ("normal_force_n", "sinkage_m"):
        np.testing.assert_allclose(aside.front[name], on_its_line.front[name], rtol=1e-12, atol=1e-15)
    assert aside.front["sinkage_m"].max() > first.front["sinkage_m"].max()  # 42 cm of snow, not 10


def _thinning_snow_fields(tmp_path, backends):
    """The full car over snow that thins across each track's tyre, on a snow field, with each backend: the field
    each run leaves, after checking that no strip was compacted past its own z_w (below its ground)."""
    from snowcontact import VehicleSetup, simulate
    from snowcontact.runs import lane_field

    x = np.arange(0.0, 3.01, 0.25)
    depths = {-1.0: 0.0, -0.5: 0.3, 0.0: 0.3, 0.5: 0.3, 1.0: 0.0}  # each track's tyre spans thinning snow
    lines = {y: (x, np.zeros_like(x), np.full_like(x, depth)) for y, depth in depths.items()}
    scenario = survey_scenario(HMMWV, read_terrain_file(_write(tmp_path / "edge.csv", lines)))
    scenario = replace(scenario, snow=replace(scenario.snow, memory="plastic"))
    fields = {}
    for backend in backends:
        fields[backend] = field = lane_field(scenario, "full-mujoco")
        simulate(scenario, "full-mujoco", setup=VehicleSetup.as_in_report(), field=field, backend=backend)
        assert np.all(field.sinkage_m <= field.max_sinkage_m)  # no strip compacted past its own z_w
        assert np.all(field.level_m >= field.ground_m - 1e-15)
        assert np.any(field.sinkage_m == field.max_sinkage_m) and np.all(field.max_pressure_pa >= 0.0)
    return fields


def test_a_track_over_snow_that_thins_across_its_tyre_presses_no_strip_below_its_ground(tmp_path):
    _thinning_snow_fields(tmp_path, ("compiled",))


@pytest.mark.slow
def test_a_track_over_snow_that_thins_across_its_tyre_presses_it_alike_on_both_backends(tmp_path):
    """The Python reference's step loop over the full car's field (most of a minute): the same field to 1e-12."""
    fields = _thinning_snow_fields(tmp_path, ("compiled", "python"))
    np.testing.assert_allclose(fields["compiled"].sinkage_m, fields["python"].sinkage_m, rtol=0, atol=1e-12)
