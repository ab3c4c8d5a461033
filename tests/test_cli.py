"""The command line: the newcomer's run, the CSV contract, one-line errors."""

import re
import subprocess
import sys

import numpy as np
import pytest

from snowcontact.cli import main

OUTPUT_COLUMNS = (
    "time_s", "x_m", "ground_m", "surface_m", "normal_force_n", "vertical_force_n", "sinkage_m", "wheel_z_m",
    "wheel_accel_mps2",
    "body_z_m", "body_accel_mps2",
)  # fmt: skip
ALONG_TRACK = ("longitudinal_force_n", "motion_resistance_n", "drive_torque_nm")
QUARTER_MUJOCO_COLUMNS = (
    "time_s", "x_m", "ground_m", "surface_m", "normal_force_n", "vertical_force_n", "sinkage_m", "wheel_z_m",
    "wheel_accel_mps2",
    *ALONG_TRACK, "body_z_m", "body_accel_mps2", "speed_mps", "belly_load_n", "belly_drag_n",
)  # fmt: skip
HALF_CAR_COLUMNS = (
    "time_s", "x_m",
    *(f"{w}_{c}" for w in ("front", "rear")
      for c in ("ground_m", "surface_m", "normal_force_n", "vertical_force_n", "sinkage_m", "wheel_z_m",
                "wheel_accel_mps2", *ALONG_TRACK)),
    "body_z_m", "pitch_rad", "body_accel_cg_mps2", "body_accel_seat_mps2", "speed_mps", "belly_load_n", "belly_drag_n",
)  # fmt: skip
"""The CSV contracts of README, written out here so that a change to them fails a test."""


def test_newcomer_run_writes_the_csv_and_a_summary(tmp_path, capsys):
    out = tmp_path / "r.csv"
    argv = ["run", "--obstacle", "bump1", "--snow-depth-m", "0.145", "--snow-density-gcc", "0.25"]
    assert main([*argv, "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "normal force variation" in summary and "max rut depth" in summary
    header = out.read_text().splitlines()[0]
    assert header.split(",") == list(OUTPUT_COLUMNS)
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape[1] == len(OUTPUT_COLUMNS) and np.all(np.isfinite(table))
    force = table[:, OUTPUT_COLUMNS.index("normal_force_n")]
    assert f"normal force variation {np.ptp(force):.1f} N" in summary
    assert tmp_path.iterdir() is not None and sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]


def test_chirp_and_describe(tmp_path, capsys):
    out = tmp_path / "c.csv"
    assert main(["run", "--chirp", "--chirp-duration-s", "2", "--snow-depth-m", "0.305", "--out", str(out)]) == 0
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table[-1, 0] == pytest.approx(2.0)
    assert main(["describe", "--vehicle", "lgp"]) == 0
    text = capsys.readouterr().out
    assert "13.80 kPa" in text and "1.740 Hz" in text and "0.415" in text and "0.299" in text


BAD_INPUTS = [
    (["--speed-kmh", "0"], "--speed-kmh"),
    (["--speed-kmh", "-8"], "--speed-kmh"),
    (["--speed-kmh", "nan"], "--speed-kmh"),
    (["--speed-kmh", "abc"], "--speed-kmh"),
    (["--ground-pressure-kpa", "0"], "--ground-pressure-kpa"),
    (["--ground-pressure-kpa", "inf"], "--ground-pressure-kpa"),
    (["--snow-depth-m", "-0.1"], "--snow-depth-m"),
    (["--snow-density-gcc", "0"], "--snow-density-gcc"),
    (["--snow-density-gcc", "-1"], "--snow-density-gcc"),
    (["--snow-density-gcc", "1.3"], "--snow-density-gcc"),
    (["--snow-density-gcc", "0.7", "--final-density", "alternative"], "--snow-density-gcc"),
    (["--final-density", "garbled"], "--final-density"),
    (["--snow-memory", "sticky"], "--snow-memory"),
    (["--dt-s", "0.01"], "--dt-s"),
    (["--dt-s", "0"], "--dt-s"),
    (["--run-up-m", "-1"], "--run-up-m"),
    (["--run-up-m", "0.1"], "--run-up-m"),
    (["--speed-kmh", "1e6"], "--speed-kmh"),
    (["--speed-kmh", "1e-6"], "--dt-s"),
    (["--model", "quarter-mujoco", "--chirp", "--ground-contact", "native"], "--ground-contact"),
    (["--run-out-m", "nan"], "--run-out-m"),
    (["--obstacle", "bump9"], "--obstacle"),
    (["--vehicle", "tank"], "--vehicle"),
    (["--model", "full"], "--model"),
    (["--profile", "spline"], "--profile"),
    (["--tire-contact", "glued"], "--tire-contact"),
    (["--chirp", "--chirp-amplitude-m", "0"], "--chirp-amplitude-m"),
    (["--chirp", "--chirp-duration-s", "-5"], "--chirp-duration-s"),
    (["--chirp", "--chirp-f1-hz", "0"], "--chirp-f1-hz"),
    (["--chirp", "--chirp-f0-hz", "-1"], "--chirp-f0-hz"),
    (["--chirp", "--profile", "report"], "--profile"),
    (["--ground-contact", "magnetic"], "--ground-contact"),
    (["--model", "quarter-mujoco", "--ground-contact", "native", "--snow-depth-m", "0.1"], "--ground-contact"),
    (["--compare-analytic"], "--compare-analytic"),
    (["--rrd", "/nonexistent/folder/run.rrd"], "--rrd"),
    (["--rrd", "run.csv"], "--rrd"),
    (["--obstacle", "0.05:-0.3"], "--obstacle"),
    (["--config", "/nonexistent/run.toml"], "--config"),
    (["--chirp", "--obstacle", "bump2"], "--obstacle"),
    (["--chirp", "--chirp-f1-hz", "1000"], "--chirp-f1-hz"),
    (["--model", "quarter-mujoco", "--ground-contact", "native", "--profile", "report"], "--profile"),
    (["--model", "quarter-mujoco", "--ground-contact", "native", "--tire-contact", "bilateral"], "--tire-contact"),
    (["--ground-pressure-kpa", "0.01"], "--ground-pressure-kpa"),
    (["--iso-road", "Z"], "--iso-road"),
    (["--iso-road", "C", "--chirp"], "--iso-road"),
    (["--iso-road", "C", "--road-length-m", "-5"], "--road-length-m"),
    (["--iso-road", "C", "--road-seed", "-1"], "--road-seed"),
    (["--iso-road", "C", "--profile", "report"], "--profile"),
    (["--snow-surface", "wavy"], "--snow-surface"),
    (["--terrain-file", "/nonexistent/terrain.csv"], "--terrain-file"),
    (["--terrain-file", "t.csv", "--obstacle", "bump1"], "--terrain-file"),
    (["--decimate", "0"], "--decimate"),
    (["--tire-model", "balloon"], "--tire-model"),
    (["--tire-model", "radial"], "--tire-model"),  # the analytic quarter-car has the point tyre only
    (["--model", "half-mujoco", "--ray-law", "cubic"], "--ray-law"),
    (["--model", "half-mujoco", "--tire-model", "point", "--ray-law", "linear"], "--ray-law"),
    (["--contact-force", "sideways"], "--contact-force"),
    (["--contact-force", "normal"], "--contact-force"),
    (["--model", "quarter-mujoco", "--contact-force", "vertical"], "--contact-force"),  # the radial tyre's rays
    (["--drive", "rocket"], "--drive"),
    (["--obstacle-side", "middle"], "--obstacle-side"),
    (["--obstacle-side", "left"], "--obstacle-side"),  # one-sided bumps need the full car's two tracks
    (["--model", "full-mujoco", "--iso-road", "C", "--obstacle-side", "left"], "--obstacle-side"),
    (["--cab-mounts", "loose"], "--cab-mounts"),
    (["--model", "half-mujoco", "--cab-mounts", "off"], "--cab-mounts"),  # only the full car has a cab
    (
        ["--model", "half-mujoco", "--drive", "constant-speed", "--wheel-torque-limit-nm", "100"],
        "--wheel-torque-limit-nm",
    ),
    (["--passes", "0"], "--passes"),
    (["--passes", "2", "--snow-memory", "elastic"], "--snow-memory"),  # passes need the snow to remember
    (["--convoy-offset-m", "0.3"], "--convoy-offset-m"),  # an offset needs a second pass
    (["--drive", "torque"], "--drive"),
    (["--model", "quarter-mujoco", "--wheel-torque-limit-nm", "0"], "--wheel-torque-limit-nm"),
    (["--model", "quarter-mujoco", "--ground-contact", "native", "--drive", "torque"], "--ground-contact"),
    (["--obstacle", ""], "--obstacle"),  # an empty value is not the default
    (["--snow-depth-m", "1e308"], "--snow-depth-m"),  # bounded by what is physical, not left to overflow
    (["--passes", "1000000", "--snow-depth-m", "0.1"], "--passes"),
    (["--passes", "2", "--convoy-offset-m", "1e308"], "--convoy-offset-m"),
    (["--obstacle", " "], "--obstacle"),
    (["--chirp-f1-hz", "5"], "--chirp-f1-hz"),  # it would do nothing without --chirp
    (["--road-seed", "3"], "--road-seed"),  # nor this without --iso-road
]
NO_BAD_VALUE = {"--chirp", "--out", "--spawn", "--quiet"}  # flags, and --out, tested on its own below


def _flags(text: str) -> set[str]:
    """The options a text names, as whole tokens: "--chirp-f1-hz = 0" names --chirp-f1-hz, not --chirp."""
    return set(re.findall(r"(?<![\w-])--[a-z0-9]+(?:-[a-z0-9]+)*(?![\w-])", text))


def test_the_bad_input_table_covers_every_option_of_run():
    from snowcontact.cli import build_parser

    _, commands = build_parser()
    options = _flags(commands["run"].parser.format_usage()) - {"--help"}  # usage lists every option, no prose
    assert options == {"--" + name.replace("_", "-") for name in commands["run"].types}
    # An option is covered by a row whose error must name it, not by appearing in a row as context
    # (--final-density in the --snow-density-gcc row, --chirp before every --chirp-* option).
    covered = {option for _, option in BAD_INPUTS}
    assert covered <= options, sorted(covered - options)
    assert options - NO_BAD_VALUE <= covered, sorted(options - NO_BAD_VALUE - covered)


@pytest.mark.parametrize(("options", "option"), BAD_INPUTS)
def test_bad_input_is_one_line_exit_2_and_no_output(tmp_path, capsys, options, option):
    out = tmp_path / "bad.csv"
    recording = [] if "--rrd" in options else ["--rrd", str(tmp_path / "bad.rrd")]
    try:
        status = main(["run", *options, "--out", str(out), *recording])
    except SystemExit as exit_:  # argparse's own errors (unknown choice, not a number)
        status = exit_.code
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    assert option in _flags(lines[0]), lines[0]
    assert list(tmp_path.iterdir()) == []


def test_installed_command_reports_bad_input_without_traceback(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", "snowcontact.cli", "run", "--snow-density-gcc", "2", "--snow-depth-m", "0.1"],
        capture_output=True,
        text=True,
    )
    assert completed.returncode == 2
    assert completed.stderr.count("\n") == 1 and "Traceback" not in completed.stderr
    assert "--snow-density-gcc = 2.0 is invalid: valid range is [0.01, 0.917) g/cm^3" in completed.stderr


def test_unwritable_output_is_rejected_before_work(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "missing" / "r.csv")]) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("snowcontact: error: --out = ") and "\n" not in message


def test_mujoco_models_write_their_csv_columns(tmp_path, capsys):
    quarter, half = tmp_path / "q.csv", tmp_path / "h.csv"
    common = ["--obstacle", "bump2", "--run-up-m", "0.5", "--run-out-m", "0.5", "--snow-depth-m", "0.145"]
    assert main(["run", "--model", "quarter-mujoco", *common, "--out", str(quarter)]) == 0
    assert main(["run", "--model", "half-mujoco", "--snow-memory", "plastic", *common, "--out", str(half)]) == 0
    assert quarter.read_text().splitlines()[0].split(",") == list(QUARTER_MUJOCO_COLUMNS)
    assert half.read_text().splitlines()[0].split(",") == list(HALF_CAR_COLUMNS)
    assert "at the seat: peak acceleration" in capsys.readouterr().out
    assert main(["run", "--model", "quarter-mujoco", "--ground-contact", "native", "--snow-depth-m", "0.1"]) == 2


def test_identical_runs_write_byte_identical_csv(tmp_path):
    argv = [
        "run",
        "--model",
        "half-mujoco",
        "--obstacle",
        "bump2",
        "--snow-depth-m",
        "0.145",
        "--snow-memory",
        "plastic",
        "--run-up-m",
        "0.5",
        "--run-out-m",
        "0.5",
    ]
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main([*argv, "--out", str(first)]) == 0
    assert main([*argv, "--out", str(second)]) == 0
    assert first.read_bytes() == second.read_bytes()


def test_config_file_sets_options_and_the_command_line_wins(tmp_path, capsys):
    config = tmp_path / "run.toml"
    config.write_text('obstacle = "bump3"\nspeed_kmh = 12\nsnow-depth-m = 0.145\n')
    assert main(["run", "--config", str(config), "--speed-kmh", "10"]) == 0
    summary = capsys.readouterr().out
    assert "bump3 at 10 km/h on 0.145 m" in summary
    config.write_text("speed_kmh = 0\n")
    assert main(["run", "--config", str(config)]) == 2
    config.write_text("warp_factor = 9\n")
    assert main(["run", "--config", str(config)]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert error.startswith(f"snowcontact: error: {config}: warp_factor = 9 is invalid"), error
    config.write_text('speed_kmh = "fast"\n')
    assert main(["run", "--config", str(config)]) == 2
    assert f"{config}: speed_kmh = 'fast' is invalid: valid range is a number" in capsys.readouterr().err
    config.write_text('model = "bogus"\n')
    assert main(["run", "--config", str(config)]) == 2
    assert f"{config}: model = 'bogus' is invalid: valid range is one of quarter" in capsys.readouterr().err
    config.write_text("snow-depth-m = [0.1, 0.2]\n")
    assert main(["run", "--config", str(config)]) == 2
    assert main(["sweep", "--config", str(config), "--out", str(tmp_path / "s.csv"), "--model", "quarter"]) == 0


def test_run_killed_at_a_random_moment_leaves_the_old_file_or_none(tmp_path):
    import random
    import signal
    import time

    out = tmp_path / "chirp.csv"
    argv = [sys.executable, "-m", "snowcontact.cli", "run", "--chirp", "--chirp-duration-s", "30", "--out", str(out)]
    rng = random.Random(7)
    for attempt in range(3):
        process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.5, 4.0))
        process.send_signal(signal.SIGKILL)
        process.wait()
        if out.exists():  # it finished before the kill, or an earlier attempt did: must be whole
            table = np.loadtxt(out, delimiter=",", skiprows=1)
            assert table.shape == (60001, len(OUTPUT_COLUMNS)), attempt
    assert not out.exists() or np.loadtxt(out, delimiter=",", skiprows=1).shape[0] == 60001


def test_a_run_stopped_by_sigterm_leaves_the_old_file_and_no_part(tmp_path):
    """A plain ``kill`` (a batch scheduler's stop) is an interrupt as Ctrl-C is: exit 130, one line, the output
    as it was and no half-written part beside it."""
    import signal
    import time

    out = tmp_path / "road.csv"
    out.write_text("old\n")
    argv = [sys.executable, "-m", "snowcontact.cli", "run", "--model", "half-mujoco", "--iso-road", "C"]
    argv += ["--road-length-m", "300", "--quiet", "--out", str(out)]
    process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(p.stat().st_size for p in tmp_path.glob(".road.csv.*")):
        time.sleep(0.05)  # until it is writing rows
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and stderr.strip() == "snowcontact: stopped", stderr
    assert out.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["road.csv"]


def test_a_machine_error_while_writing_is_one_line_and_leaves_no_part(tmp_path, capsys, monkeypatch):
    """A full disk (ENOSPC) is the machine's, not the input's: exit 1, one line naming the error."""
    import errno

    from snowcontact import output

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output.np, "savetxt", full)
    out = tmp_path / "run.csv"
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "0.5", "--quiet", "--out", str(out)]) == 1
    assert capsys.readouterr().err.strip() == "snowcontact: error: No space left on device"
    assert not list(tmp_path.iterdir())


def test_a_viewer_that_does_not_come_up_is_one_warning_and_the_run_stands(tmp_path, capsys, monkeypatch):
    import rerun as rr

    from snowcontact import recording

    def no_display(*args, **kwargs):
        raise RuntimeError("gRPC has been unable to connect for 6s\nmore")

    monkeypatch.setattr(recording, "check_viewer", lambda option: "rerun")
    monkeypatch.setattr(rr, "spawn", no_display)
    out = tmp_path / "run.csv"
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "0.5", "--quiet", "--spawn", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    (line,) = [line for line in captured.err.splitlines() if "viewer" in line]
    assert line.startswith("snowcontact: warning: the rerun viewer did not come up (gRPC has been unable")
    assert out.exists() and "normal force variation" in captured.out


def test_a_chirp_too_long_for_memory_is_refused_in_seconds(capsys):
    assert main(["run", "--chirp", "--chirp-duration-s", "1e9"]) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("snowcontact: error: --chirp-duration-s = ") and "valid range is <= " in message
    assert " s within the " in message and " m within" not in message


@pytest.mark.parametrize("density", ["0.001", "0.917", "1.1"])
def test_a_density_no_snow_has_is_refused(density, capsys):
    argv = ["run", "--snow-depth-m", "0.145", "--snow-density-gcc", density, "--final-density", "literal"]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip().endswith("[0.01, 0.917) g/cm^3: snow, no lighter than the lightest new "
                                                    "snow and lighter than ice")  # fmt: skip


def test_outputs_follow_their_extension_or_are_refused_before_work(tmp_path, capsys):
    import pyarrow.parquet as pq

    for out, rrd in (("same.csv", "same.csv"), ("run.txt", None), ("run.csv", "run.csv.rrd.csv")):
        argv = ["run", "--out", str(tmp_path / out)] + ([] if rrd is None else ["--rrd", str(tmp_path / rrd)])
        assert main(argv) == 2
    assert not list(tmp_path.iterdir())
    parquet, csv_path = tmp_path / "run.parquet", tmp_path / "run.csv"
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "0.5", "--out", str(parquet)]) == 0
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "0.5", "--out", str(csv_path)]) == 0
    table = pq.read_table(parquet)
    assert table.column_names == list(OUTPUT_COLUMNS)
    upper = tmp_path / "RUN.PARQUET"  # the extension decides the format whatever its case
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "0.5", "--out", str(upper)]) == 0
    assert pq.read_table(upper).equals(table)
    np.testing.assert_allclose(
        np.column_stack([table[name].to_numpy() for name in OUTPUT_COLUMNS]),
        np.loadtxt(csv_path, delimiter=",", skiprows=1),
        rtol=1e-11,
    )


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["sweep", "--obstacle", ",", "--out", "OUT.csv"], "--obstacle"),
        (["sweep", "--vehicle", "", "--out", "OUT.csv"], "--vehicle"),
        (["sweep", "--speed-kmh", "4:8:inf", "--out", "OUT.csv"], "--speed-kmh"),
        (["sweep", "--model", "full-car", "--out", "OUT.csv"], "--model"),
        (["sweep", "--out", "OUT.txt"], "--out"),
        (["sweep", "--workers", "0", "--out", "OUT.csv"], "--workers"),
        (["sweep", "--scheduler", "tcp://127.0.0.1:9", "--out", "OUT.csv"], "--scheduler"),
        (["speed-limit", "--max-speed-kmh", "nan"], "--max-speed-kmh"),
        (["speed-limit", "--min-speed-kmh", "0"], "--min-speed-kmh"),
        (["speed-limit", "--accel-limit-g", "-1"], "--accel-limit-g"),
        (["run", "--config=/nonexistent.toml"], "--config"),
    ],
)
def test_sweep_and_speed_limit_bad_input(tmp_path, capsys, argv, option):
    argv = [token.replace("OUT", str(tmp_path / "out")) for token in argv]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], lines
    assert list(tmp_path.iterdir()) == []


def test_iso_road_run_is_seeded(tmp_path, capsys):
    argv = ["run", "--iso-road", "D", "--road-length-m", "20", "--snow-depth-m", "0.145"]
    first, second, other = tmp_path / "1.csv", tmp_path / "2.csv", tmp_path / "3.csv"
    assert main([*argv, "--out", str(first)]) == 0
    assert main([*argv, "--out", str(second)]) == 0
    assert main([*argv, "--road-seed", "5", "--out", str(other)]) == 0
    assert first.read_bytes() == second.read_bytes() != other.read_bytes()
    ground = np.loadtxt(first, delimiter=",", skiprows=1, usecols=2)
    assert 0.005 < np.ptp(ground) < 0.5 and "ISO 8608 class D road" in capsys.readouterr().out


def test_long_runs_show_progress_and_quiet_hides_it(capsys):
    argv = ["run", "--chirp", "--chirp-duration-s", "30"]  # 60,000 steps
    assert main(argv) == 0
    assert "simulating" in capsys.readouterr().err
    assert main([*argv, "--quiet"]) == 0
    assert "simulating" not in capsys.readouterr().err
    assert main(["run", "--obstacle", "bump2", "--run-up-m", "1"]) == 0  # a short run: no bar
    assert "simulating" not in capsys.readouterr().err


def test_many_passes_show_their_progress(capsys):
    argv = ["run", "--passes", "3", "--snow-depth-m", "0.1", "--run-up-m", "1", "--run-out-m", "1"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "passes" in err and "3/3" in err, err
    assert main([*argv, "--quiet"]) == 0
    assert "passes" not in capsys.readouterr().err


def test_progress_reports_steps_in_order():
    from snowcontact import RunSpec

    seen = []
    RunSpec(model="half-mujoco", obstacle="flat", run_up_m=6.0).simulate(
        progress=lambda done, total: seen.append((done, total))
    )
    assert len(seen) >= 2 and [d for d, _ in seen] == sorted(d for d, _ in seen) and all(d <= t for d, t in seen)


def test_decimated_csv_is_every_nth_row_of_the_full_one(tmp_path):
    full, thin = tmp_path / "full.csv", tmp_path / "thin.csv"
    argv = ["run", "--obstacle", "bump1", "--run-up-m", "0.5", "--run-out-m", "0.5", "--quiet"]
    assert main([*argv, "--out", str(full)]) == 0
    assert main([*argv, "--out", str(thin), "--decimate", "7"]) == 0
    rows = full.read_text().splitlines()
    assert thin.read_text().splitlines() == [rows[0], *rows[1::7]]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_streamed_output_is_the_same_bytes_as_one_written_whole(tmp_path, suffix):
    from snowcontact.output import ROW_GROUP_ROWS, ColumnWriter, write_columns

    rng = np.random.default_rng(1)
    rows = 2 * ROW_GROUP_ROWS + 12_345  # whole blocks and a partial one
    columns = {"time_s": np.arange(rows) * 5e-4, "force_n": rng.normal(7e3, 500.0, rows)}
    whole, streamed = tmp_path / f"whole{suffix}", tmp_path / f"streamed{suffix}"
    write_columns(whole, columns)
    with ColumnWriter(streamed) as writer:
        for start in range(0, rows, 7_777):
            writer.append({name: values[start : start + 7_777] for name, values in columns.items()})
    assert streamed.read_bytes() == whole.read_bytes()


def test_a_stream_that_fails_leaves_no_file(tmp_path):
    from snowcontact.output import ColumnWriter

    path = tmp_path / "out.csv"
    with pytest.raises(ValueError, match="non-finite"), ColumnWriter(path) as writer:
        writer.append({"a": np.ones(3)})
        writer.append({"a": np.array([1.0, np.nan])})
    assert list(tmp_path.iterdir()) == []


def test_an_input_is_never_an_output_and_empty_paths_are_refused(tmp_path, capsys):
    survey = tmp_path / "survey.csv"
    survey.write_text("x_m,ground_m,snow_depth_m\n0,0,0.1\n10,0,0.1\n")
    before = survey.read_bytes()
    config = tmp_path / "run.toml"
    config.write_text('obstacle = "bump2"\n')
    cases = [
        (["run", "--terrain-file", str(survey), "--out", str(survey)], "--out", "--terrain-file input"),
        (["run", "--config", str(config), "--rrd", str(config)], "--rrd", "--config input"),
        (["sweep", "--terrain-file", str(survey), "--out", str(survey)], "--out", "--terrain-file input"),
        (["speed-limit", "--terrain-file", str(survey), "--out", str(survey)], "--out", "--terrain-file input"),
        (["run", "--out", ""], "--out", "non-empty"),
        (["sweep", "--out", "", "--snow-depth-m", "0,0.1"], "--out", "non-empty"),
        (["reproduce", "--out", ""], "--out", "non-empty"),
        (["generate-models", "--out", " "], "--out", "non-empty"),
    ]
    for argv, option, reason in cases:
        assert main(argv) == 2, argv
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert option in _flags(line) and reason in line, line
    assert survey.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.toml", "survey.csv"]


def test_a_config_file_not_in_utf8_is_refused_in_one_line(tmp_path, capsys):
    config = tmp_path / "run.toml"
    config.write_bytes("snow_depth_m = 0.1\n".encode("utf-16"))
    assert main(["run", "--config", str(config)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--config" in line and "UTF-8" in line


def test_spawn_finds_the_viewer_of_this_environment_or_says_what_to_do(tmp_path, capsys, monkeypatch):
    from pathlib import Path

    from snowcontact import recording

    monkeypatch.setenv("PATH", "")  # a venv that is not activated: its bin/ is not on PATH
    assert recording.viewer_path() == str(Path(sys.executable).parent / "rerun")
    monkeypatch.setattr(recording, "viewer_path", lambda: None)
    out = tmp_path / "r.csv"
    assert main(["run", "--spawn", "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--spawn" in _flags(line) and "pip install rerun-sdk" in line and "--rrd" in line
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, option, reason",
    [
        (["speed-limit", "--min-speed-kmh", "1e-300"], "--min-speed-kmh", "fits in memory"),
        (["sweep", "--speed-kmh", "0:100:0.0001"], "--speed-kmh", "at most 100,000 values (1,000,001 here)"),
        (
            ["sweep", "--speed-kmh", "1:100:0.01", "--snow-depth-m", "0:1:0.001"],
            "--speed-kmh",
            "9901 speed_kmh x 1001 snow_depth_m = 9,910,901",
        ),
        (["describe", "--snow-depth-m", "1e308"], "--snow-depth-m", "[0, 10] m"),
    ],
)
def test_sizes_and_magnitudes_are_checked_before_work_naming_the_option_given(tmp_path, capsys, argv, option, reason):
    out = ["--out", str(tmp_path / "t.csv")] if argv[0] in ("sweep", "speed-limit") else []
    assert main([*argv, *out]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert option in _flags(line) and reason in line, line
    assert list(tmp_path.iterdir()) == []


def test_an_option_a_config_file_sets_twice_is_refused_naming_both_spellings(tmp_path, capsys):
    config = tmp_path / "run.toml"
    config.write_text("speed_kmh = 10\nspeed-kmh = 20\n")
    assert main(["run", "--config", str(config)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "speed-kmh" in line and "speed_kmh" in line and "set once" in line, line


@pytest.mark.parametrize("length", ["-1", "0", "0.1"])
def test_a_run_up_shorter_than_the_tyre_radius_gets_one_range_whatever_its_sign(length, capsys):
    assert main(["run", "--run-up-m", length, "--quiet"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith("valid range is >= the tyre radius 0.4699 m"), line
