"""The snow surface as users meet it: uniform, deposited or level over an obstacle, and measured terrain files."""

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from snowcontact import ParameterError, RunSpec, SnowCover, obstacle_scenario, simulate, vehicle
from snowcontact.cli import main
from snowcontact.params import GAUSSIAN_SIGMA_PER_CUTOFF
from snowcontact.terrain import DepositedSurface, read_terrain_file
from snowcontact.tire import VehicleSetup

REPORT = VehicleSetup.as_in_report()
"""The report's tyre and drive: these tests check the report's model in MuJoCo."""

HMMWV = vehicle("hmmwv")


def test_level_and_uniform_are_identical_on_flat_ground():
    uniform = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145), run_up_m=1.0, run_out_m=1.0)
    level = replace(uniform, snow_surface="level")
    a, b = simulate(uniform).columns(), simulate(level).columns()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_level_snow_is_thinner_on_the_bump_top():
    # Hand: bump 1 is 7.62 cm high; a level cover of 14.5 cm leaves 14.5 - 7.62 = 6.88 cm on its top,
    # z_w = 0.0688 (1 - 0.25 / 0.50) = 0.0344 m (CRREL final density at 55 kPa); uniform keeps 14.5 cm,
    # z_w = 0.0725 m. The level virgin surface stays at 0.145 m over the bump.
    uniform = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), profile="point")
    level = replace(uniform, snow_surface="level")
    top = np.array([uniform.ground.centre_m])
    assert float(level.local_snow(top)[0][0]) == pytest.approx(0.0688, abs=1e-12)
    assert float(level.track(top).max_sinkage_m[0]) == pytest.approx(0.0344, abs=1e-12)
    assert float(uniform.track(top).max_sinkage_m[0]) == pytest.approx(0.0725, abs=1e-12)
    assert float(level.track(top).virgin_surface_m[0]) == pytest.approx(0.145, abs=1e-12)
    assert float(level.snow_top_m(top)[0]) == pytest.approx(0.145, abs=1e-12)
    # The tyre meets a flat surface: less normal-force variation than over the uniform cover's bump.
    force = {name: simulate(s).front["normal_force_n"] for name, s in (("uniform", uniform), ("level", level))}
    assert np.ptp(force["level"]) < np.ptp(force["uniform"])
    # A bump taller than the cover pokes through: no snow on its top, the tyre meets the bump.
    poking = replace(level, snow=SnowCover(0.05))
    assert float(poking.local_snow(top)[0][0]) == 0.0
    assert float(poking.track(top).virgin_surface_m[0]) == pytest.approx(0.0762, abs=1e-12)


class _Sine:
    """A sinusoidal ground of one wavelength, m."""

    def __init__(self, wavelength_m: float, amplitude_m: float = 0.01):
        self.wavelength_m, self.amplitude_m = wavelength_m, amplitude_m

    def elevation_m(self, x_m):
        return self.amplitude_m * np.sin(2 * np.pi * np.asarray(x_m, dtype=float) / self.wavelength_m)


@pytest.mark.parametrize("wavelength_per_depth, rtol", [(0.5, 0.02), (1.0, 5e-3), (3.0, 5e-3)])
def test_deposited_snow_passes_relief_as_the_iso_gaussian_filter(wavelength_per_depth, rtol):
    # Hand: ISO 16610-21's Gaussian passes exp(-ln 2 (cut-off / wavelength)^2) of a sinusoid's amplitude, 50 % at
    # the cut-off; the deposited surface's cut-off is the depth, so 1/16, 1/2 and 2^(-1/9) = 0.926 pass (the
    # shortest wavelength within the 8 samples per sigma's linear interpolation).
    depth_m = 0.145
    ground = _Sine(wavelength_per_depth * depth_m)
    surface = DepositedSurface(ground, depth_m, GAUSSIAN_SIGMA_PER_CUTOFF * depth_m)
    x_m = np.linspace(0.0, 3 * ground.wavelength_m, 601)
    where = np.abs(ground.elevation_m(x_m)) > 0.5 * ground.amplitude_m
    passed = (surface.elevation_m(x_m[where]) - depth_m) / ground.elevation_m(x_m[where])
    np.testing.assert_allclose(passed, np.exp(-np.log(2) / wavelength_per_depth**2), rtol=rtol)


def test_deposited_snow_gives_a_position_one_height_whatever_is_asked_with_it():
    surface = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), snow_surface="deposited").deposited_surface
    x_m = np.linspace(0.0, 3.0, 301)
    np.testing.assert_array_equal(surface.elevation_m(x_m)[100:120], surface.elevation_m(x_m[100:120]))


@pytest.mark.parametrize("profile", ["point", "envelope"])
def test_deposited_snow_lies_between_uniform_and_level(profile):
    # Thin snow (1 cm, cut-off far below bump 1's 30.5 cm chord) keeps the bump under the snow: uniform; snow ten
    # times deeper than the chord is smoothed toward level (hand: the bump's 1.55e-2 m^2 section spread over a
    # Gaussian of sigma 0.187 x 3.05 m peaks at 1.55e-2 / (2.507 x 0.571) = 1.08 cm, 14 % of its height and
    # falling as 1 / depth). Between, the snow over the top is thinner
    # than the depth but thicker than level's, and the cover keeps its depth on average along the track.
    def surface_relief_m(scenario):
        x_m = np.linspace(0.0, scenario.distance_m, 4001)
        top_m = scenario.wheel_profile.elevation_m(x_m) + scenario.local_snow(x_m)[0]
        return float(np.ptp(top_m))

    relief = {}
    for depth_m in (0.01, 0.145, 3.05):
        uniform = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(depth_m), profile=profile)
        relief[depth_m] = {
            surface: surface_relief_m(replace(uniform, snow_surface=surface))
            for surface in ("uniform", "deposited", "level")
        }
    assert relief[0.01]["deposited"] == pytest.approx(relief[0.01]["uniform"], rel=0.01)
    assert relief[3.05]["deposited"] == pytest.approx(0.0108, rel=0.05)
    assert relief[0.145]["level"] < relief[0.145]["deposited"] < relief[0.145]["uniform"]
    deposited = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), profile=profile, snow_surface="deposited")
    x_m = np.linspace(0.0, deposited.distance_m, 20001)
    assert float(np.mean(deposited.local_snow(x_m)[0])) == pytest.approx(0.145, rel=1e-3)


def test_deposited_snow_softens_the_crossing_less_than_level():
    uniform = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), profile="point")
    forces = {
        surface: np.ptp(simulate(replace(uniform, snow_surface=surface)).front["normal_force_n"])
        for surface in ("uniform", "deposited", "level")
    }
    assert forces["level"] < forces["deposited"] < forces["uniform"]


def test_a_snow_field_and_a_full_car_run_lie_on_the_deposited_surface():
    """The 2-D snow field's virgin level is the deposited surface of each strip's own ground (a bump under the
    left track only: smoothed there, flat beside it), and a full-car run over it crosses."""
    from snowcontact import SnowField

    scenario = obstacle_scenario(
        HMMWV, "bump1", snow=SnowCover(0.145), snow_surface="deposited", obstacle_side="left", profile="point",
        run_up_m=1.0, run_out_m=1.0,
    )  # fmt: skip
    field = SnowField(scenario, -5.0, scenario.distance_m + 5.0, half_width_m=1.5)
    for row, y_m in enumerate(field.y_m):
        along = scenario.at_y(float(y_m))
        np.testing.assert_array_equal(field.initial_level_m[row], along.snow_top_m(field.x_m))
    left = int(np.argmin(np.abs(field.y_m - 0.91)))
    right = int(np.argmin(np.abs(field.y_m + 0.91)))
    assert np.ptp(field.initial_level_m[right]) == 0.0
    assert 0.0762 * 0.95 < np.ptp(field.initial_level_m[left]) < 0.0762
    result = simulate(scenario, "full-mujoco", field=field)
    assert result.crossed


def test_deposited_snow_refuses_what_it_cannot_mean(tmp_path):
    with pytest.raises(ParameterError, match=r"profile.*point or envelope with a deposited"):
        obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), profile="report", snow_surface="deposited")
    path = tmp_path / "terrain.csv"
    x = np.linspace(0.0, 4.0, 9)
    _write_terrain(path, x, np.zeros_like(x), np.full_like(x, 0.1))
    with pytest.raises(ParameterError, match=r"snow_surface.*uniform with a terrain file"):
        RunSpec(model="quarter", terrain_file=str(path), snow_surface="deposited").scenario()


def _write_terrain(path, x, ground, depth=None, density=None):
    columns = {"x_m": x, "ground_m": ground}
    if depth is not None:
        columns["snow_depth_m"] = depth
    if density is not None:
        columns["snow_density_gcc"] = density
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows(zip(*(map(repr, values.tolist()) for values in columns.values()), strict=True))


def _sampled_positions_m(scenario) -> np.ndarray:
    """Where a run samples its ground (its steps and half steps): a survey there holds the bump as the run sees it."""
    return scenario.speed_mps * scenario.dt_s * np.arange(2 * scenario.step_count + 1) / 2


@pytest.mark.parametrize("memory", ["elastic", "plastic"])
def test_a_terrain_file_of_a_builtin_bump_gives_the_builtin_run(tmp_path, memory):
    spec = RunSpec(obstacle="bump1", snow_depth_m=0.145, snow_memory=memory, profile="point", run_up_m=1.0)
    builtin = spec.scenario()
    x = _sampled_positions_m(builtin)
    path = tmp_path / "bump1.csv"
    _write_terrain(path, x, builtin.ground.elevation_m(x), np.full(x.size, 0.145))
    surveyed = replace(spec, obstacle=None, snow_depth_m=0.0, terrain_file=str(path))
    a, b = simulate(builtin).columns(), surveyed.simulate().columns()
    for name in a:
        np.testing.assert_allclose(b[name], a[name], rtol=1e-9, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("surface", ["uniform", "deposited", "level"])
def test_a_survey_of_the_ground_alone_takes_the_cover_as_a_builtin_ground_does(tmp_path, surface):
    spec = RunSpec(obstacle="bump1", snow_depth_m=0.145, snow_surface=surface, profile="point", run_up_m=1.0)
    builtin = spec.scenario()
    x = _sampled_positions_m(builtin)
    path = tmp_path / "bump1_ground.csv"
    _write_terrain(path, x, builtin.ground.elevation_m(x))
    surveyed = replace(spec, obstacle=None, terrain_file=str(path))
    assert not surveyed.scenario().surveys_snow and surveyed.scenario().snow.depth_m == 0.145
    a, b = simulate(builtin).columns(), surveyed.simulate().columns()
    # The deposited surface smooths the survey's straight segments as it smooths the bump's arc: the same to
    # the samples' spacing (0.6 mm at 8 km/h and half steps).
    tolerance = 1e-9 if surface != "deposited" else 2e-4
    for name in a:
        np.testing.assert_allclose(b[name], a[name], rtol=tolerance, atol=tolerance * 10e3, err_msg=name)
    with pytest.raises(ParameterError, match=r"snow_depth_m.*unset with a --terrain-file that gives the snow"):
        _write_terrain(path, x, builtin.ground.elevation_m(x), np.full(x.size, 0.145))
        surveyed.scenario()


def test_a_2d_survey_of_the_ground_alone_blends_its_lines_without_snow(tmp_path):
    x = np.linspace(0.0, 6.0, 61)
    rows = [(y, xi, 0.05 * (y > 0) * math.exp(-((xi - 3.0) ** 2) / 0.1)) for y in (-0.5, 0.0, 0.5) for xi in x.tolist()]
    path = tmp_path / "field.csv"
    path.write_text("y_m,x_m,ground_m\n" + "".join(f"{y!r},{xi!r},{g!r}\n" for y, xi, g in rows))
    field = read_terrain_file(path)
    assert not field.surveys_snow and not field.at_y(0.25).surveys_snow
    assert float(field.at_y(0.25).elevation_m(3.0)) == pytest.approx(0.025)
    scenario = RunSpec(model="full-mujoco", terrain_file=str(path), snow_depth_m=0.1).scenario()
    left = scenario.on_side("left")
    assert float(left.local_snow(np.array([1.0]))[0][0]) == 0.1  # the cover's depth on the surveyed ground
    assert float(left.snow_top_m(np.array([3.0]))[0]) == pytest.approx(0.05 + 0.1, rel=1e-12)  # held at y = 0.5


def test_a_terrain_file_with_densities_and_a_drift(tmp_path, capsys):
    x = np.linspace(-1.0, 8.0, 901)
    depth = np.where(x < 4.0, 0.10, 0.30)  # a drift from x = 4 m
    density = np.where(x < 4.0, 0.20, 0.25)
    path = tmp_path / "drift.csv"
    _write_terrain(path, x, np.zeros_like(x), depth, density)
    out = tmp_path / "drift_run.csv"
    assert main(["run", "--terrain-file", str(path), "--out", str(out)]) == 0
    table = np.genfromtxt(out, delimiter=",", names=True)
    before, after = table["sinkage_m"][table["x_m"] < 3.0], table["sinkage_m"][table["x_m"] > 6.0]
    # Hand: z_w = h (1 - rho / 0.50); d = z_w (1 - exp(-P / (C_r rho))) at P = 55 kPa.
    expected_before = 0.10 * (1 - 0.20 / 0.5) * (1 - np.exp(-55e3 / (48.36e3 * 0.20)))
    expected_after = 0.30 * (1 - 0.25 / 0.5) * (1 - np.exp(-55e3 / (48.36e3 * 0.25)))
    assert before[10] == pytest.approx(expected_before, rel=1e-6)
    assert after[-1] == pytest.approx(expected_after, rel=1e-3)
    assert "terrain" in capsys.readouterr().out


BAD_TERRAIN = [
    ("x_m,ground_m,snow_density_gcc\n0,0,0.25\n0.1,0,0.25\n", "snow_depth_m, which snow_density_gcc needs"),
    ("x_m,snow_depth_m\n0,0.1\n0.1,0.1\n", "missing: ground_m"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n0,0,0.1\n", "increasing"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n2,0,0.1\n", "0.5 m apart"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n0.1,nan,0.1\n", "ground_m"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n0.1,0,-0.1\n", "depth in [0, 10] m"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n0.1,0,20\n", "bad.csv:3' is invalid: valid range is a depth in [0, 10] m"),
    ("x_m,ground_m,snow_depth_m\n0,0,0.1\n0.1,0,abc\n", "a number"),
    ("x_m,ground_m,snow_depth_m,snow_density_gcc\n0,0,0.1,0.25\n0.1,0,0.1,-1\n", "[0.01, 0.917) g/cm^3"),
    ("x_m,ground_m,snow_depth_m,snow_density_gcc\n0,0,0.1,0.25\n0.1,0,0.1,0.95\n", "bad.csv:3"),
]


@pytest.mark.parametrize(("text", "said"), BAD_TERRAIN)
def test_bad_terrain_files_are_one_line_errors(tmp_path, capsys, text, said):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ParameterError, match="terrain_file"):
        read_terrain_file(path)
    assert main(["run", "--terrain-file", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("snowcontact: error: --terrain-file") and "\n" not in error and said in error


def test_a_terrain_file_of_a_builtin_bump_gives_the_builtin_half_car_run(tmp_path):
    from snowcontact import resolve_run
    from snowcontact.multibody.prepare import prepare_run
    from snowcontact.multibody.track import SURFACE_SPACING_M

    spec = RunSpec(
        model="half-mujoco",
        obstacle="bump2",
        snow_depth_m=0.145,
        profile="point",
        run_up_m=1.0,
        tire_model="point",
        contact_force="vertical",
        drive="constant-speed",
    )
    builtin = spec.scenario()
    # The survey holds the bump at the points the MuJoCo contact samples its track on.
    grid = prepare_run(resolve_run(builtin, "half-mujoco", setup=REPORT)).contact.window.surface_x_m
    assert grid[1] - grid[0] == pytest.approx(SURFACE_SPACING_M)
    x = grid[grid <= builtin.distance_m]
    x = np.append(x, builtin.distance_m) if x[-1] < builtin.distance_m else x
    path = tmp_path / "bump2.csv"
    _write_terrain(path, x, builtin.ground.elevation_m(x), np.full(x.size, 0.145))
    surveyed = replace(spec, obstacle=None, snow_depth_m=0.0, terrain_file=str(path))
    a, b = simulate(builtin, "half-mujoco", setup=REPORT).columns(), surveyed.simulate().columns()
    for name in a:
        # The ground column is read at the wheels, between survey points, where linear interpolation
        # is off by at most spacing * slope jump / 4 at the bump's edges: 0.5 mm * 0.69 / 4 = 8.6e-5 m.
        tolerance = 8.6e-5 if name.endswith("ground_m") else 1e-9
        np.testing.assert_allclose(b[name], a[name], rtol=1e-9, atol=tolerance, err_msg=name)


def test_sweeps_and_speed_limits_take_a_terrain_file(tmp_path):
    x = np.arange(-0.5, 6.0, 0.25)
    path = tmp_path / "survey.csv"
    _write_terrain(path, x, np.zeros_like(x), np.full(x.size, 0.145))
    out = tmp_path / "sweep.csv"
    assert main(["sweep", "--terrain-file", str(path), "--speed-kmh", "4,8", "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [row["terrain_file"] for row in rows] == [str(path)] * 2 and rows[0]["obstacle"] == ""
    limits = tmp_path / "limits.csv"
    argv = ["speed-limit", "--terrain-file", str(path), "--max-speed-kmh", "6", "--out", str(limits), "--quiet"]
    assert main(argv) == 0
    assert next(csv.DictReader(limits.open()))["limited_by"] == "none"


@pytest.mark.parametrize(
    "header, reason",
    [
        ("x_m,ground_m,snow_depth_m,snow_density_g_cc", "unknown column snow_density_g_cc"),
        ("x_m,ground_m,snow_depth_m,snow_depth_m", "column snow_depth_m twice"),
    ],
)
def test_a_misspelled_or_repeated_column_is_refused_not_dropped(tmp_path, header, reason):
    from snowcontact.terrain import read_terrain_file

    path = tmp_path / "survey.csv"
    path.write_text(f"{header}\n0,0,0.1,0.2\n1,0,0.1,0.2\n")
    with pytest.raises(ParameterError, match=reason) as error:
        read_terrain_file(path)
    assert error.value.name == "terrain_file"
