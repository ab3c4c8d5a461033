"""Sweeps: grid parsing, identical rows for any parallelism, resume after SIGKILL; speed limits."""

import os
import signal
import subprocess
import sys
import time

import pytest

from snowcontact import ParameterError
from snowcontact.planner import speed_limit
from snowcontact.ride import crossing_metrics
from snowcontact.sweep import SweepCase, SweepOptions, build_grid, parse_numbers, run_sweep, simulate_case

OPTIONS = SweepOptions(run_up_m=0.5, run_out_m=1.0)


def test_ranges_include_both_ends_and_lists_mix():
    assert parse_numbers("speed_kmh", "4:32:4") == [4, 8, 12, 16, 20, 24, 28, 32]
    assert parse_numbers("snow_depth_m", "0,0.145,0.305") == [0, 0.145, 0.305]
    assert parse_numbers("snow_depth_m", "0:0.3:0.1,0.5") == [0, 0.1, 0.2, 0.3, 0.5]
    for bad in ("a,b", "1:2", "5:1:1", "0:1:0"):
        with pytest.raises(ParameterError):
            parse_numbers("speed_kmh", bad)


def test_grid_is_validated_before_any_work():
    with pytest.raises(ParameterError, match="snow_density_gcc"):
        build_grid(["bump1"], [8.0], [0.1], [1.5], ["hmmwv"], ["quarter"], OPTIONS)
    with pytest.raises(ParameterError, match="obstacle"):
        build_grid(["bump9"], [8.0], [0.0], [0.25], ["hmmwv"], ["quarter"], OPTIONS)


def _grid():
    return build_grid(["bump2", "0.05:0.4"], [6.0, 12.0], [0.0, 0.145], [0.25], ["hmmwv"], ["quarter"], OPTIONS)


def test_one_two_workers_and_dask_give_the_same_rows(tmp_path):
    from distributed import LocalCluster

    cases = _grid()
    serial = run_sweep(cases, OPTIONS, tmp_path / "serial.csv", workers=1)
    parallel = run_sweep(cases, OPTIONS, tmp_path / "parallel.csv", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask_rows = run_sweep(cases, OPTIONS, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert serial == parallel == dask_rows
    assert [row["index"] for row in serial] == list(range(len(cases)))
    text = (tmp_path / "serial.csv").read_bytes()
    assert text == (tmp_path / "parallel.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
    assert not (tmp_path / "serial.csv.parts").exists()
    # One scenario rerun directly gives the same numbers.
    direct = crossing_metrics(simulate_case(cases[3], OPTIONS))
    assert serial[3]["peak_body_accel_mps2"] == direct.peak_body_accel_mps2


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
    case = SweepCase(0, "bump1", 8.0, 0.0, 0.25, "hmmwv", "quarter")
    limits = [speed_limit(case, OPTIONS, accel_limit_g=g, max_speed_kmh=30.0) for g in (1.2, 1.4, 1.6)]
    speeds = [limit.speed_limit_kmh for limit in limits]
    assert speeds == sorted(speeds)
    for g, limit in zip((1.2, 1.4, 1.6), limits, strict=True):
        at_limit = crossing_metrics(
            simulate_case(SweepCase(0, "bump1", limit.speed_limit_kmh, 0.0, 0.25, "hmmwv", "quarter"), OPTIONS)
        )
        assert at_limit.peak_body_accel_g < g
        if limit.limited_by == "shock":
            beyond = limit.speed_limit_kmh + 0.1
            over = crossing_metrics(
                simulate_case(SweepCase(0, "bump1", beyond, 0.0, 0.25, "hmmwv", "quarter"), OPTIONS)
            )
            assert over.peak_body_accel_g >= g
