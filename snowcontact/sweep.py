"""Parameter sweeps: a grid of scenarios run in parallel, resumable, reproducible.

Each finished scenario is written at once as its own small JSON file in a
journal folder beside the output (``<out>.parts/``), under a name made of its
grid index and a hash of its inputs. A sweep killed at any moment and run again
skips what is in the journal, so no scenario is lost or run twice; the output
is assembled in grid order at the end, so it is identical whatever the number
of workers or the order they finish in. Work goes to local processes
(``workers``) or to a Dask distributed cluster (``scheduler``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import shutil
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError, check_positive
from snowcontact.mujoco_sim import MUJOCO_MODELS, simulate_mujoco
from snowcontact.output import atomic_path, check_finite_rows
from snowcontact.output import write_rows as write_csv_rows
from snowcontact.params import SnowCover, vehicle
from snowcontact.quarter_car import simulate_quarter_car, simulate_quarter_car_batch
from snowcontact.ride import CrossingMetrics, crossing_metrics
from snowcontact.scenario import DEFAULT_DT_S, Scenario, obstacle_scenario
from snowcontact.terrain import OBSTACLES, CircularBump

SWEEP_MODELS: tuple[str, ...] = ("quarter", *MUJOCO_MODELS)
METRIC_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(CrossingMetrics))
MAX_RANGE_VALUES = 100_000
CHUNK_SIZE = 8
"""Scenarios per unit of work: small enough to lose little when killed, large enough to batch."""


def parse_numbers(name: str, text: str) -> list[float]:
    """``0,0.145,0.305`` or ``start:stop:step`` (both ends included), or a mix: ``4:32:4,40``."""
    values: list[float] = []
    for item in str(text).split(","):
        parts = item.strip().split(":")
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            raise ParameterError(name, text, "numbers: a,b,c or start:stop:step") from None
        if not all(np.isfinite(numbers)):
            raise ParameterError(name, text, "finite numbers: a,b,c or start:stop:step")
        if len(numbers) == 1:
            values.append(numbers[0])
        elif len(numbers) == 3:
            start, stop, step = numbers
            if not (step > 0 and stop >= start) or (stop - start) / step > MAX_RANGE_VALUES:
                raise ParameterError(name, text, "start:stop:step with step > 0, stop >= start")
            count = int(np.floor((stop - start) / step + 1e-9)) + 1
            values += [round(start + i * step, 12) for i in range(count)]
        else:
            raise ParameterError(name, text, "numbers: a,b,c or start:stop:step")
    return values


def parse_names(name: str, text: str) -> list[str]:
    names = [item.strip() for item in str(text).split(",") if item.strip()]
    if not names:
        raise ParameterError(name, text, "a comma-separated list of at least one name")
    return names


def obstacle_from_name(name: str) -> CircularBump | str:
    """A table-1 bump name or flat, or ``height_m:chord_m``."""
    if name in OBSTACLES or name == "flat":
        return name
    parts = name.split(":")
    try:
        height, chord = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(
            "obstacle", name, "flat, " + ", ".join(OBSTACLES) + " or height_m:chord_m (e.g. 0.05:0.3)"
        ) from None
    return CircularBump(height, chord)


@dataclass(frozen=True)
class SweepCase:
    """One scenario of a sweep (inputs only; options shared by the sweep are in ``SweepOptions``)."""

    index: int
    obstacle: str
    speed_kmh: float
    snow_depth_m: float
    snow_density_gcc: float
    vehicle: str
    model: str

    def key(self, options: SweepOptions) -> str:
        """Hash of every input, so a journal entry is only reused for the same scenario."""
        payload = json.dumps([asdict(self), asdict(options)], sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepOptions:
    """Options shared by every scenario of a sweep."""

    profile: str = "point"
    snow_memory: str = "elastic"
    final_density: str = "literal"
    run_up_m: float = 2.0
    run_out_m: float = 3.0
    dt_s: float = DEFAULT_DT_S


def scenario_of(case: SweepCase, options: SweepOptions) -> Scenario:
    snow = SnowCover(case.snow_depth_m, case.snow_density_gcc, options.final_density, options.snow_memory)
    return obstacle_scenario(
        vehicle(case.vehicle),
        obstacle_from_name(case.obstacle),
        case.speed_kmh,
        options.run_up_m,
        options.run_out_m,
        snow=snow,
        profile=options.profile,
        dt_s=options.dt_s,
    )


def simulate_case(case: SweepCase, options: SweepOptions):
    scenario = scenario_of(case, options)
    if case.model == "quarter":
        return simulate_quarter_car(scenario)
    return simulate_mujoco(scenario, case.model)


def run_case(case: SweepCase, options: SweepOptions) -> dict:
    """Inputs and metrics of one scenario, as a flat row."""
    metrics = crossing_metrics(simulate_case(case, options))
    return {**asdict(case), **metrics.as_dict()}


def run_cases(cases: Sequence[SweepCase], options: SweepOptions) -> list[dict]:
    """Rows of several scenarios: analytic quarter-cars on elastic snow go through one batch."""
    batchable = options.snow_memory == "elastic"
    quarter = [case for case in cases if case.model == "quarter" and batchable]
    rows = {}
    if quarter:
        results = simulate_quarter_car_batch([scenario_of(case, options) for case in quarter])
        for case, result in zip(quarter, results, strict=True):
            rows[case.index] = {**asdict(case), **crossing_metrics(result).as_dict()}
    for case in cases:
        if case.index not in rows:
            rows[case.index] = run_case(case, options)
    return [rows[case.index] for case in cases]


def build_grid(
    obstacles: Sequence[str],
    speeds_kmh: Sequence[float],
    depths_m: Sequence[float],
    densities_gcc: Sequence[float],
    vehicles: Sequence[str],
    models: Sequence[str],
    options: SweepOptions,
) -> list[SweepCase]:
    """Every combination, in a fixed order; each is validated before any work."""
    for model in models:
        if model not in SWEEP_MODELS:
            raise ParameterError("model", model, "one of " + ", ".join(SWEEP_MODELS))
    for speed in speeds_kmh:
        check_positive("speed_kmh", speed)
    cases = [
        SweepCase(index, *values)
        for index, values in enumerate(
            itertools.product(obstacles, speeds_kmh, depths_m, densities_gcc, vehicles, models)
        )
    ]
    validated: set = set()
    for case in cases:
        signature = (case.obstacle, case.speed_kmh, case.snow_depth_m, case.snow_density_gcc, case.vehicle)
        if signature not in validated:
            scenario_of(case, options)
            validated.add(signature)
    return cases


def _journal_dir(out_path: Path) -> Path:
    return out_path.with_name(out_path.name + ".parts")


def _part_path(journal: Path, case: SweepCase, options: SweepOptions) -> Path:
    return journal / f"{case.index:07d}-{case.key(options)}.json"


def _write_part(path: Path, row: dict) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps(row))


def run_sweep(
    cases: Sequence[SweepCase],
    options: SweepOptions,
    out_path: str | os.PathLike,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], Iterable] | None = None,
) -> list[dict]:
    """Run the cases not yet in the journal, then write all rows to ``out_path`` (CSV or Parquet).

    Args:
        progress: ``progress(total, done)`` returns an object with ``update(n)``
            (a tqdm bar, for example), or None.
    """
    out_path = Path(out_path)
    client = _dask_client(scheduler) if scheduler is not None else None
    journal = _journal_dir(out_path)
    journal.mkdir(parents=True, exist_ok=True)
    todo = [case for case in cases if not _part_path(journal, case, options).exists()]
    bar = progress(len(cases), len(cases) - len(todo)) if progress else None

    def finished(case: SweepCase, row: dict) -> None:
        _write_part(_part_path(journal, case, options), row)
        if bar is not None:
            bar.update(1)

    chunks = [todo[i : i + CHUNK_SIZE] for i in range(0, len(todo), CHUNK_SIZE)]
    if client is not None:
        with client:
            _run_dask(chunks, options, client, finished)
    elif workers > 1 and len(chunks) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_cases, chunk, options): chunk for chunk in chunks}
            for future in as_completed(futures):
                for case, row in zip(futures[future], future.result(), strict=True):
                    finished(case, row)
    else:
        for chunk in chunks:
            for case, row in zip(chunk, run_cases(chunk, options), strict=True):
                finished(case, row)
    if bar is not None and hasattr(bar, "close"):
        bar.close()

    rows = [json.loads(_part_path(journal, case, options).read_text()) for case in cases]
    write_rows(out_path, rows)
    shutil.rmtree(journal)
    return rows


DASK_CONNECT_TIMEOUT_S = 5


def _dask_client(scheduler: str):
    """Connect before any work, so an unreachable scheduler is a one-line error."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as error:
        raise ParameterError(
            "scheduler", scheduler, f"a reachable Dask scheduler address, e.g. tcp://host:8786 ({type(error).__name__})"
        ) from None


def _run_dask(chunks: Sequence[Sequence[SweepCase]], options: SweepOptions, client, finished) -> None:
    from distributed import as_completed as dask_completed

    futures = client.map(run_cases, chunks, options=options, pure=False)
    by_key = {future.key: chunk for future, chunk in zip(futures, chunks, strict=True)}
    for future in dask_completed(futures):
        for case, row in zip(by_key[future.key], future.result(), strict=True):
            finished(case, row)


def write_rows(path: Path, rows: Sequence[dict]) -> None:
    """Write sweep rows as CSV, or as Parquet for a ``.parquet`` path, atomically; never a NaN."""
    if path.suffix != ".parquet":
        write_csv_rows(path, rows)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    check_finite_rows(rows)
    with atomic_path(path) as temporary:
        pq.write_table(pa.Table.from_pylist(list(rows)), temporary)
