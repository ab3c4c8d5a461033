"""The mobility limit in level snow: the scan and bisection find the depth where a vehicle stops, the command line
writes its table and plot, and bad input is one line."""

import pytest

from snowcontact.cli import main
from snowcontact.errors import ParameterError
from snowcontact.mobility import MobilityRun, MobilitySearch, mobility_limit, mobility_scenario


def _threshold_run(stuck_from_m: float, final_density: str = "crrel"):
    """A stand-in vehicle that crosses any snow shallower than ``stuck_from_m``, its coefficient the depth; it
    checks that the search hands it ``final_density``."""

    def run(vehicle, density, depth_m, search):
        assert search.final_density == final_density
        if depth_m < stuck_from_m:
            return MobilityRun(depth_m, True, depth_m, "", 0.0)
        return MobilityRun(depth_m, False, None, "belly", 0.6)

    return run


@pytest.mark.parametrize("stuck_from_m", [0.05, 0.37, 0.8, 1.19])
def test_the_search_brackets_the_depth_where_the_vehicle_stops_to_its_resolution(stuck_from_m):
    search = MobilitySearch(scan_step_m=0.2, resolution_m=0.05)
    limit = mobility_limit("hmmwv", 0.25, search, _threshold_run(stuck_from_m))
    assert limit.deepest_crossed_m < stuck_from_m <= limit.stuck_depth_m
    assert limit.stuck_depth_m - limit.deepest_crossed_m <= 0.05 + 1e-9
    assert limit.stopped_by == "belly"
    depths = [run.depth_m for run in limit.runs]
    assert len(depths) == len(set(depths))  # no depth run twice
    assert all(row["limited_by"] == "belly" for row in limit.rows())


def test_the_search_hands_every_run_its_final_density_and_its_rows_name_it():
    search = MobilitySearch(scan_step_m=0.5, resolution_m=0.25, final_density="crrel-eq7")
    limit = mobility_limit("hmmwv", 0.25, search, _threshold_run(0.8, "crrel-eq7"))
    assert {row["final_density"] for row in limit.rows()} == {"crrel-eq7"}


def test_a_vehicle_crossing_every_depth_scanned_has_no_limit():
    limit = mobility_limit("hmmwv", 0.25, MobilitySearch(max_depth_m=1.0, scan_step_m=0.25), _threshold_run(5.0))
    assert limit.stuck_depth_m is None and limit.deepest_crossed_m == pytest.approx(1.0)
    assert limit.stopped_by == "" and {row["limited_by"] for row in limit.rows()} == {"none"}


def test_the_command_names_only_the_depths_and_densities_outside_the_laws_fit(capsys):
    argv = ["mobility", "--vehicles", "hmmwv", "--model", "quarter-mujoco", "--max-depth-m", "0.45"]
    argv += ["--scan-step-m", "0.15", "--resolution-m", "0.1", "--quiet", "--workers", "1"]
    assert main([*argv, "--densities-gcc", "0.2"]) == 0
    (line,) = [line for line in capsys.readouterr().err.splitlines() if "CRREL" in line]
    assert "tried depths above 0.37 m (to 0.45 m), outside the" in line
    assert "0.15" not in line and "densities" not in line
    assert main([*argv, "--densities-gcc", "0.2,0.3", "--max-depth-m", "0.3"]) == 0
    (line,) = [line for line in capsys.readouterr().err.splitlines() if "CRREL" in line]
    assert "tried densities above 0.25 g/cm^3 (to 0.3 g/cm^3), outside the" in line and "depths" not in line


def test_the_command_says_once_that_the_radial_tyre_does_not_feel_the_lgps_ground_pressure(capsys):
    """With the radial tyre the lgp preset (the HMMWV at 13.8 kPa) gives the HMMWV's limits: said before the search,
    once, for the lgp alone; the point tyre applies its pressure and says nothing."""
    argv = ["mobility", "--vehicles", "hmmwv,lgp,lgp", "--densities-gcc", "0.25", "--model", "quarter-mujoco"]
    argv += ["--max-depth-m", "0.1", "--scan-step-m", "0.1", "--resolution-m", "0.1", "--quiet", "--workers", "1"]
    assert main(argv) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "does not feel" in line]
    assert len(lines) == 1 and lines[0].startswith("snowcontact: warning: lgp: the radial tyre does not feel")
    assert main([*argv, "--tire-model", "point"]) == 0
    assert "does not feel" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"max_depth_m": 20.0}, "max_depth_m"),
        ({"scan_step_m": 3.0}, "scan_step_m"),
        ({"scan_step_m": 1e-6}, "scan_step_m"),  # finer than any resolution: the step is at fault, not the latter
        ({"resolution_m": 0.5}, "resolution_m"),
        ({"final_density": "ice"}, "final_density"),
    ],
)
def test_a_search_that_cannot_run_is_refused_naming_the_parameter(options, name):
    with pytest.raises(ParameterError) as error:
        MobilitySearch(**options)
    assert error.value.name == name


def test_the_search_runs_on_the_final_density_it_names():
    """CRREL 95-7's eq. 7 at the HMMWV's 55 kPa: rho_f = 0.519 + 0.0023 x 55 = 0.6455 g/cm^3, z_w in 1 m of
    0.25 g/cm^3 snow 1 - 0.25 / 0.6455 = 0.6127 m (the table's 0.50 g/cm^3: 0.5 m)."""
    for reading, max_sinkage_m in (("crrel", 0.5), ("crrel-eq7", 0.61270)):
        law = mobility_scenario("hmmwv", 0.25, 1.0, 8.0, reading).snow_law
        assert law.max_sinkage_m == pytest.approx(max_sinkage_m, rel=1e-4)


def test_the_command_writes_the_table_and_the_plot_and_the_hmmwv_stops_on_its_belly(tmp_path, capsys):
    """The real half-car in 0.25 g/cm^3 snow, coarsely: it crosses 0.75 m and is stuck in 1.5 m, the snow carrying
    more of it than its tyres (test_deep_snow)."""
    table, plot = tmp_path / "mobility.csv", tmp_path / "mobility.png"
    argv = ["mobility", "--vehicles", "hmmwv", "--densities-gcc", "0.25", "--max-depth-m", "1.5"]
    argv += ["--scan-step-m", "0.75", "--resolution-m", "0.75", "--quiet", "--out", str(table), "--plot", str(plot)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "0.75 m, stuck at 1.50 m by belly" in printed
    lines = table.read_text().splitlines()
    assert len(lines) == 3 and "resistance_coefficient" in lines[0]
    assert plot.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--vehicles", "tank", "--vehicles = 'tank' is invalid"),
        ("--densities-gcc", "0.6", "--densities-gcc = 0.6 is invalid"),
        ("--densities-gcc", "light", "--densities-gcc = 'light' is invalid"),
        ("--resolution-m", "0.5", "--resolution-m = 0.5 is invalid"),
        ("--plot", "m.jpg", "--plot"),
    ],
)
def test_bad_mobility_input_is_one_line_and_exit_status_2(option, value, message, capsys):
    assert main(["mobility", option, value, "--quiet"]) == 2
    error = capsys.readouterr().err
    assert message in error and len(error.strip().splitlines()) == 1


def _stopped(drive_torque_nm: float, tyres_n: float, belly_n: float):
    """The last row of a half-car's run: both wheels' drive torque and vertical force, the belly's load."""
    from types import SimpleNamespace

    import numpy as np

    from snowcontact import VehicleSetup

    wheel = {"drive_torque_nm": np.array([drive_torque_nm]), "vertical_force_n": np.array([tyres_n / 2])}
    body = {"belly_load_n": np.array([belly_n])}
    return SimpleNamespace(wheels={"front": wheel, "rear": wheel}, body=body, setup=VehicleSetup())


def test_what_stopped_a_vehicle_is_the_driveline_then_the_belly_then_traction():
    from snowcontact.ride import stop_cause
    from snowcontact.tire import VehicleSetup

    most_nm = VehicleSetup().wheel_torque_limit_nm
    assert stop_cause(_stopped(most_nm, 4e3, 9e3)) == "driveline"  # every wheel at its largest torque
    assert stop_cause(_stopped(0.9 * most_nm, 4e3, 9e3)) == "belly"  # the snow carries more than the tyres
    assert stop_cause(_stopped(0.9 * most_nm, 9e3, 4e3)) == "traction"
