"""Long routes in constant memory: a run held in a moving track window, rated and written block by block.

A run's surface, snow constants and own rut are sampled in a window that moves on with the
vehicle (``WongContact.follow``); the CLI rates the blocks of rows as they come (``RunTally``)
and streams them to the table (``output.ColumnWriter``). None of it may change a number: a
route run in small tiles equals the same route held whole, the blocks' metrics equal the whole
run's, and the streamed table is the same bytes as the whole table written at once.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from snowcontact import RunSpec, RunTally, SnowCover, VehicleSetup, crossing_metrics, road_scenario, vehicle
from snowcontact.cli import main
from snowcontact.multibody.contact import WongContact
from snowcontact.output import write_columns
from snowcontact.result import Result
from snowcontact.runs import resolve_run, simulate, simulate_blocks
from snowcontact.terrain import SampledEnvelope, iso_8608_road

HMMWV = vehicle("hmmwv")
REPORT = VehicleSetup.as_in_report()
SMALL_WINDOW_AHEAD_M = 2.0
"""The wheels move the window on every 2 m: a 12 m road moves it several times."""


PLASTIC = SnowCover(0.145, memory="plastic")


def _road(snow: SnowCover = PLASTIC):
    return road_scenario(HMMWV, "C", 12.0, seed=3, speed_kmh=20.0, run_up_m=2.0, snow=snow)


def _moves(monkeypatch) -> list[float]:
    moves = []
    follow = WongContact.follow

    def counted(self, rear_x_m):
        first = self.window.first_sample
        follow(self, rear_x_m)
        if self.window.first_sample != first:
            moves.append(rear_x_m)

    monkeypatch.setattr(WongContact, "follow", counted)
    return moves


@pytest.mark.parametrize(
    ("setup", "backend", "model"),
    [
        (REPORT, "compiled", "half-mujoco"),  # the wheel-following envelope, sampled where it is asked for
        (VehicleSetup(), "compiled", "half-mujoco"),  # radial rays, torque drive, the belly
        (REPORT, "python", "quarter-mujoco"),
    ],
    ids=["report-compiled", "default-compiled", "report-python"],
)
def test_a_route_in_tiles_equals_the_route_held_whole(setup, backend, model, monkeypatch):
    scenario = _road()
    whole = simulate(scenario, model, backend=backend, setup=setup)
    moves = _moves(monkeypatch)
    tiled_run = resolve_run(scenario, model, setup=setup, backend=backend, window_ahead_m=SMALL_WINDOW_AHEAD_M)
    tiled = Result.concatenate(list(tiled_run.blocks()))
    assert len(moves) >= 3  # the window moved on, the rut dropped what was behind it
    assert np.max(whole.front["sinkage_m"]) > 0.01  # the wheels pressed ruts: the rear wheel meets the front's
    for name, values in whole.columns().items():
        scale = max(float(np.max(np.abs(values))), 1e-6)
        assert float(np.max(np.abs(tiled.columns()[name] - values))) <= 1e-12 * scale, name


def test_the_blocks_of_a_run_rate_as_the_whole_run():
    """Filters carried over from block to block: shock, absorbed power and ISO r.m.s. of the road's steady part."""
    scenario = _road(snow=SnowCover(0.0))
    blocks = list(simulate_blocks(scenario, "half-mujoco", setup=REPORT))
    assert len(blocks) > 1
    tally = RunTally()
    for block in blocks:
        tally.add(block)
    streamed, whole = tally.metrics(), crossing_metrics(Result.concatenate(blocks))
    assert whole.absorbed_power_w > 0.0 and whole.weighted_rms_accel_mps2 > 0.0
    for field in dataclasses.fields(whole):
        reference, value = getattr(whole, field.name), getattr(streamed, field.name)
        if isinstance(reference, float):
            assert value == pytest.approx(reference, rel=1e-12, abs=1e-12), field.name
        else:
            assert value == reference, field.name


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_the_streamed_table_is_the_whole_table(tmp_path, suffix, capsys):
    options = ["--model", "half-mujoco", "--iso-road", "C", "--road-length-m", "12", "--speed-kmh", "20"]
    options += ["--tire-model", "point", "--contact-force", "vertical", "--drive", "constant-speed", "--quiet"]
    streamed, decimated = tmp_path / f"streamed{suffix}", tmp_path / f"decimated{suffix}"
    main(["run", *options, "--out", str(streamed)])
    main(["run", *options, "--out", str(decimated), "--decimate", "7"])
    spec = RunSpec(
        model="half-mujoco",
        iso_road="C",
        road_length_m=12.0,
        speed_kmh=20.0,
        tire_model="point",
        contact_force="vertical",
        drive="constant-speed",
    )
    spec_result = spec.simulate()
    assert spec_result.time_s.size > 5000  # more than one block of rows
    reference = tmp_path / f"whole{suffix}"
    write_columns(reference, spec_result.columns())
    assert streamed.read_bytes() == reference.read_bytes()
    write_columns(reference, {name: values[::7] for name, values in spec_result.columns().items()})
    assert decimated.read_bytes() == reference.read_bytes()
    assert f"wrote {spec_result.time_s[::7].size} rows" in capsys.readouterr().out


def test_the_envelope_is_the_same_wherever_it_is_asked_for():
    ground = iso_8608_road("D", 30.0, seed=2)
    envelope = SampledEnvelope(ground, 0.45, 0.0, 30.0)
    x = np.linspace(-1.0, 31.0, 4001)
    everywhere = envelope.elevation_m(x)
    for part in (slice(0, 10), slice(1000, 1400), slice(3990, None), slice(2000, 2001)):
        np.testing.assert_array_equal(envelope.elevation_m(x[part]), everywhere[part])
    # The envelope rides on the ground and touches it: never below, and at most the bumps' reach above.
    heights = ground.elevation_m(x)
    assert np.all(everywhere >= heights - 1e-12)
    assert np.min(everywhere - heights) < 1e-3
