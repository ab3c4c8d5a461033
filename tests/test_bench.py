"""The benchmark harness runs and reports finite ratios (speed targets are for the benchmark, not tests)."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from snowcontact import SnowCover, obstacle_scenario, simulate, studies, vehicle
from snowcontact.cli import main
from snowcontact.quarter_car import simulate_quarter_car_batch
from snowcontact.snow import WongSnowLaw
from snowcontact.studies import EXPERIMENTS_DIR, load_experiment
from snowcontact.sweep import run_case


def test_report_table_method_is_within_its_step_of_the_exact_solve():
    benchmarks = load_experiment(EXPERIMENTS_DIR / "benchmarks.py")
    law = WongSnowLaw.for_corner(SnowCover(0.145, 0.25), vehicle("hmmwv"))
    overlap = np.linspace(0.0, 0.2, 2001)
    table = benchmarks.report_table_sinkage(law, overlap)
    assert np.max(np.abs(table - law.sinkage_m(overlap))) <= benchmarks.TABLE_STEP_M


def test_batch_equals_one_scenario_at_a_time():
    scenarios = [
        obstacle_scenario(
            vehicle(name), bump, speed, 1.0, 2.0, snow=SnowCover(depth, 0.25, memory="elastic"), profile=profile
        )
        for name in ("hmmwv", "lgp")
        for bump in ("bump1", "bump3")
        for speed in (6.0, 14.0)
        for depth in (0.0, 0.145)
        for profile in ("point", "envelope")
    ]
    for single, batched in zip((simulate(s) for s in scenarios), simulate_quarter_car_batch(scenarios), strict=True):
        for name, values in single.columns().items():
            np.testing.assert_allclose(batched.columns()[name], values, rtol=0, atol=1e-12 * max(np.ptp(values), 1))


ALL_BENCHMARKS = {
    "fresh_process",
    "sinkage_solve",
    "snow_callback",
    "plastic_callback",
    "full_car",
    "rollout_threads",
    "batched_quarter_car",
    "half_car_sweep",
    "dt_accuracy",
    "route_memory",
}
QUICKEST = ("sinkage_solve", "rollout_threads", "batched_quarter_car", "half_car_sweep")
"""The benchmarks that take a few seconds each at their quick sizes (the whole quick bench is a slow test)."""


def _bench_writes_finite_ratios(tmp_path, capsys, only: tuple[str, ...] | None) -> None:
    out = tmp_path / "bench.json"
    argv = ["bench", "--quick", "--json", str(out)] + ([] if only is None else ["--only", ",".join(only)])
    assert main(argv) == 0
    results = json.loads(out.read_text())
    assert set(results) == (ALL_BENCHMARKS if only is None else set(only))
    for name, values in results.items():
        for key, value in values.items():
            assert math.isfinite(value) and value >= 0, (name, key)
    assert "speed_ratio" in capsys.readouterr().out


def test_the_quickest_benchmarks_write_finite_ratios_and_a_bad_name_is_refused(tmp_path, capsys):
    _bench_writes_finite_ratios(tmp_path, capsys, QUICKEST)
    assert main(["bench", "--quick", "--only", "sinkage_solve,warp_drive"]) == 2
    assert "only" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_quick_writes_finite_ratios(tmp_path, capsys):
    _bench_writes_finite_ratios(tmp_path, capsys, None)


PEAKS = ("normal_force_variation_n", "min_normal_force_n", "peak_seat_accel_mps2", "peak_shock_accel_mps2",
         "max_sinkage_m", "min_belly_clearance_m")  # fmt: skip


@pytest.mark.parametrize(("memory", "bump", "speed_kmh", "depth_m"), [("elastic", "bump1", 4.0, 0.2),
                         ("elastic", "bump3", 24.0, 0.0), ("plastic", "bump2", 12.0, 0.4)])  # fmt: skip
def test_the_sweep_benchmarks_short_run_up_and_run_out_keep_the_crossings_peaks(memory, bump, speed_kmh, depth_m):
    """The crossing starts at its static equilibrium at speed, and its peaks are over half a metre after the rear
    wheel leaves the bump: the 10,000-crossing benchmark's 0.5 m each way gives the peaks of the default 5 m."""
    benchmarks = load_experiment(EXPERIMENTS_DIR / "benchmarks.py")
    short = benchmarks.sweep_10000_grid()[0]
    case = replace(short, snow_memory=memory, obstacle=bump, speed_kmh=speed_kmh, snow_depth_m=depth_m)
    rows = [run_case(replace(case, run_up_m=length, run_out_m=length)) for length in (short.run_up_m, 5.0)]
    assert short.run_up_m == short.run_out_m < 5.0
    for name in PEAKS:
        assert rows[0][name] == pytest.approx(rows[1][name], rel=1e-3, abs=1e-9), name


def test_bench_sweep_10000_runs_the_real_sweep_first_and_writes_its_figures(tmp_path, monkeypatch):
    """``--sweep-10000`` (here on every 1000th crossing of the grid, the other benchmarks left out)."""
    load = studies.load_experiment

    def subset(path):
        module = load(path)
        full = module.bench_sweep_10000
        module.bench_sweep_10000 = lambda every, **options: full(every=every * 1000, **options)
        module.BENCHMARKS = {}
        return module

    monkeypatch.setattr(studies, "load_experiment", subset)
    out = tmp_path / "bench.json"
    assert main(["bench", "--sweep-10000", "--json", str(out)]) == 0
    written = json.loads(out.read_text())
    figures, default = written["sweep_10000"], written["sweep_10000_default"]
    benchmarks = load_experiment(EXPERIMENTS_DIR / "benchmarks.py")
    grid = benchmarks.sweep_10000_grid()
    assert {spec.tire_model for spec in grid} == {"point"}
    assert {spec.tire_model for spec in benchmarks.sweep_10000_grid("default")} == {None}  # VehicleSetup()'s
    assert default["scenarios"] == figures["scenarios"] and default["target_minutes"] == 10.0
    assert len(grid) >= 10_000 and figures["scenarios"] == len(grid[::1000]) and figures["workers"] == 2
    assert {spec.obstacle for spec in grid} == {"bump1", "bump2", "bump3"} and min(s.snow_depth_m for s in grid) == 0
    assert {spec.snow_memory for spec in grid} == {"elastic", "plastic"} and {s.model for s in grid} == {"half-mujoco"}
    for key, value in figures.items():
        assert math.isfinite(value) and value >= 0, key
    assert figures["over_limit"] == pytest.approx(figures["minutes"] / figures["limit_minutes"])
    assert figures["target_minutes"] == benchmarks.SWEEP_10000_TARGET_MINUTES["report"]
    assert figures["bare_physics_ms"] > 0 and figures["run_elastic_ms"] > 0 and figures["run_plastic_ms"] > 0
