"""Sweeps: grid parsing, identical rows for any parallelism, resume after SIGKILL; speed limits."""

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from snowcontact import ParameterError, RunSpec
from snowcontact.cli import main
from snowcontact.planner import speed_limit
from snowcontact.ride import crossing_metrics
from snowcontact.sweep import build_grid, parse_numbers, run_sweep

BASE = RunSpec(run_up_m=0.5, run_out_m=1.0)


def test_ranges_include_both_ends_and_lists_mix():
    assert parse_numbers("speed_kmh", "4:32:4") == [4, 8, 12, 16, 20, 24, 28, 32]
    assert parse_numbers("snow_depth_m", "0,0.145,0.305") == [0, 0.145, 0.305]
    assert parse_numbers("snow_depth_m", "0:0.3:0.1,0.5") == [0, 0.1, 0.2, 0.3, 0.5]
    for bad in ("a,b", "1:2", "5:1:1", "0:1:0"):
        with pytest.raises(ParameterError):
            parse_numbers("speed_kmh", bad)


def test_grid_is_validated_before_any_work():
    with pytest.raises(ParameterError, match="snow_density_gcc"):
        build_grid(BASE, {"snow_depth_m": [0.1], "snow_density_gcc": [1.5]})
    with pytest.raises(ParameterError, match="obstacle"):
        build_grid(BASE, {"obstacle": ["bump9"]})
    with pytest.raises(ParameterError, match="dt_s"):
        build_grid(BASE, {"dt_s": [1e-4, 2e-4]})


def _grid():
    return build_grid(BASE, {"obstacle": ["bump2", "0.05:0.4"], "speed_kmh": [6.0, 12.0], "snow_depth_m": [0.0, 0.145]})


def test_one_two_workers_and_dask_give_the_same_rows(tmp_path):
    from distributed import LocalCluster

    cases = _grid()
    serial = run_sweep(cases, tmp_path / "serial.csv", workers=1)
    parallel = run_sweep(cases, tmp_path / "parallel.csv", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask_rows = run_sweep(cases, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert serial == parallel == dask_rows
    assert [row["speed_kmh"] for row in serial[:4]] == [6.0, 6.0, 12.0, 12.0]
    text = (tmp_path / "serial.csv").read_bytes()
    assert text == (tmp_path / "parallel.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
    assert not (tmp_path / "serial.csv.parts").exists()
    # One scenario rerun directly gives the same numbers.
    direct = crossing_metrics(cases[3].simulate())
    assert serial[3]["peak_shock_accel_mps2"] == pytest.approx(direct.peak_shock_accel_mps2, rel=1e-12)


SWEEP_ARGS = [
    "sweep", "--obstacle", "bump1,bump3", "--speed-kmh", "4:16:2", "--snow-depth-m", "0,0.145",
    "--run-up-m", "0.5", "--run-out-m", "1",
]  # fmt: skip


def _sweep_command(out, workers):
    return [sys.executable, "-m", "snowcontact.cli", *SWEEP_ARGS, "--out", str(out), "--workers", str(workers)]


def test_sweep_killed_mid_run_resumes_to_exactly_the_uninterrupted_rows(tmp_path):
    reference = tmp_path / "reference.csv"
    subprocess.run(_sweep_command(reference, 2), check=True, capture_output=True)
    out = tmp_path / "killed.csv"
    process = subprocess.Popen(
        _sweep_command(out, 1), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    journal = tmp_path / "killed.csv.parts"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(journal.glob("*.json"))) < 5:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = len(list(journal.glob("*.json")))
    assert 5 <= done < 28, "the sweep should have been killed part-way"
    assert not out.exists()
    subprocess.run(_sweep_command(out, 2), check=True, capture_output=True)
    assert out.read_bytes() == reference.read_bytes()


def test_speed_limit_is_monotone_in_the_limit_and_matches_direct_runs():
    spec = replace(BASE, speed_kmh=8.0)
    limits = [speed_limit(spec, accel_limit_g=g, max_speed_kmh=30.0) for g in (1.2, 1.4, 1.6)]
    speeds = [limit.speed_limit_kmh for limit in limits]
    assert speeds == sorted(speeds)
    for g, limit in zip((1.2, 1.4, 1.6), limits, strict=True):
        at_limit = crossing_metrics(replace(spec, speed_kmh=limit.speed_limit_kmh).simulate())
        assert at_limit.peak_shock_g < g
        if limit.limited_by == "shock":
            over = crossing_metrics(replace(spec, speed_kmh=limit.speed_limit_kmh + 0.1).simulate())
            assert over.peak_shock_g >= g


COMMON = ["--run-up-m", "1", "--run-out-m", "1.5", "--snow-depth-m", "0.145", "--snow-memory", "plastic"]


@pytest.mark.parametrize("model", ["quarter", "half-mujoco"])
def test_a_sweep_row_equals_the_run_of_the_same_case(tmp_path, capsys, model):
    """The sweep and ``run`` share one option table: same defaults, same scenario, same metrics."""
    out = tmp_path / "sweep.csv"
    argv = ["--model", model, "--obstacle", "bump1", *COMMON]
    assert main(["sweep", *argv, "--speed-kmh", "6,9", "--out", str(out), "--workers", "1"]) == 0
    import csv

    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 and rows[1]["run_up_m"] == "1.0" and rows[1]["snow_memory"] == "plastic"
    run_csv = tmp_path / "run.csv"
    assert main(["run", *argv, "--speed-kmh", "9", "--out", str(run_csv)]) == 0
    summary = capsys.readouterr().out
    spec = RunSpec(model=model, obstacle="bump1", speed_kmh=9.0, run_up_m=1.0, run_out_m=1.5, snow_depth_m=0.145,
                   snow_memory="plastic")  # fmt: skip
    metrics = crossing_metrics(spec.simulate()).as_dict()
    assert metrics["absorbed_power_w"] is None and rows[1]["absorbed_power_w"] == ""  # a crossing: rated by shock
    for name, value in metrics.items():
        if isinstance(value, bool):
            assert rows[1][name] == str(value), name
        elif value is not None:
            assert float(rows[1][name]) == pytest.approx(value, rel=1e-12, abs=1e-12), name
    assert f"NRMM shock (30 Hz low-pass) {metrics['peak_shock_accel_mps2'] / 9.80665:.3f} g" in summary
    # The run's CSV is the same simulation: its peak force matches the row's force variation's top.
    import numpy as np

    table = np.genfromtxt(run_csv, delimiter=",", names=True)
    force = table["normal_force_n"] if model == "quarter" else table["front_normal_force_n"]
    assert float(np.ptp(force)) == pytest.approx(float(rows[1]["normal_force_variation_n"]), rel=1e-10)


def test_half_mujoco_sweep_on_dask_worker_processes_equals_the_local_sweep(tmp_path):
    """The native contact in a Dask worker process: it once read past mjData and crashed workers."""
    from distributed import LocalCluster

    base = replace(BASE, model="half-mujoco", snow_depth_m=0.145, snow_memory="plastic")
    specs = build_grid(base, {"obstacle": ["bump1", "bump3"], "speed_kmh": [8.0, 12.0]})
    local = run_sweep(specs, tmp_path / "local.csv", workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(specs, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert remote == local
    assert (tmp_path / "local.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
