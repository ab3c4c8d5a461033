"""Long variants of CI's checks: run with ``pytest -m slow``."""

import csv

import pytest
from hypothesis import HealthCheck, given, settings

from snowcontact import RunSpec, studies
from snowcontact.sweep import build_grid, run_sweep
from tests import test_properties as properties

pytestmark = pytest.mark.slow


def test_full_reproduce_writes_every_study(tmp_path):
    rows = studies.reproduce(tmp_path, quick=False)
    with open(tmp_path / "summary.csv") as handle:
        summary = list(csv.DictReader(handle))
    assert len(summary) == len(rows) > 100
    names = {"S1", "S2-S4", "S5", "S6", "S7", "S8", "S9", "S10", "S11", "S12", "S13"}
    assert {row["study"] for row in summary} == names


def test_half_car_sweep_is_identical_on_one_and_two_workers(tmp_path):
    base = RunSpec(model="half-mujoco", run_up_m=1.0, run_out_m=2.0, snow_memory="plastic")
    grid = {"obstacle": ["bump1", "bump3"], "speed_kmh": [6.0, 10.0, 14.0], "snow_depth_m": [0.0, 0.145, 0.305]}
    cases = build_grid(base, {**grid, "vehicle": ["hmmwv", "lgp"]})
    one = run_sweep(cases, tmp_path / "one.csv", workers=1)
    two = run_sweep(cases, tmp_path / "two.csv", workers=2)
    assert one == two
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=properties.scenarios)
def test_many_analytic_runs_are_physical_or_refused(p):
    properties.test_analytic_runs_are_physical_or_refused.hypothesis.inner_test(p)
