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
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError
from snowcontact.output import atomic_path, check_finite_rows
from snowcontact.output import write_rows as write_csv_rows
from snowcontact.quarter_car import simulate_quarter_car_batch
from snowcontact.ride import crossing_metrics
from snowcontact.runs import SWEEP_FIELDS, RunSpec
from snowcontact.validity import validity_warnings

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


def spec_key(spec: RunSpec) -> str:
    """Hash of every input, so a journal entry is only reused for the same scenario."""
    payload = json.dumps(asdict(spec), sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def row_of(spec: RunSpec, result) -> dict:
    """Every setting of the run, its metrics, and its validity warnings ("; "-joined, empty if none)."""
    metrics = crossing_metrics(result)
    return {**asdict(spec), **metrics.as_dict(), "warnings": "; ".join(validity_warnings(result, metrics))}


def run_case(spec: RunSpec) -> dict:
    """The row of one scenario: what ``snowcontact run`` of the same spec gives."""
    return row_of(spec, spec.simulate())


def run_cases(specs: Sequence[RunSpec]) -> list[dict]:
    """Rows of several scenarios: analytic quarter-cars on elastic snow go through one batch."""
    batch = [i for i, spec in enumerate(specs) if spec.model == "quarter" and spec.snow_memory == "elastic"]
    rows: dict[int, dict] = {}
    if batch:
        results = simulate_quarter_car_batch([specs[i].scenario() for i in batch])
        rows.update({i: row_of(specs[i], result) for i, result in zip(batch, results, strict=True)})
    return [rows[i] if i in rows else run_case(spec) for i, spec in enumerate(specs)]


def build_grid(base: RunSpec, values: dict[str, Sequence]) -> list[RunSpec]:
    """Every combination of ``values`` (lists for ``SWEEP_FIELDS``) over ``base``, in a fixed order.

    Each is validated before any work; a speed left to its default is written as
    the bump's test speed, an obstacle left to its default as ``bump1``.
    """
    names = [name for name in SWEEP_FIELDS if name in values]
    for name in values:
        if name not in SWEEP_FIELDS:
            raise ParameterError(name, values[name], "a single value (lists only for " + ", ".join(SWEEP_FIELDS) + ")")
        if not values[name]:
            raise ParameterError(name, values[name], "at least one value")
    specs = []
    for combination in itertools.product(*(values[name] for name in names)):
        spec = replace(base, **dict(zip(names, combination, strict=True)))
        scenario = spec.scenario()
        resolved = {"speed_kmh": scenario.speed_kmh}
        if spec.obstacle is None and not spec.chirp and spec.iso_road is None:
            resolved["obstacle"] = "bump1"
        specs.append(replace(spec, **resolved))
    return specs


def _journal_dir(out_path: Path) -> Path:
    return out_path.with_name(out_path.name + ".parts")


def _part_path(journal: Path, index: int, spec: RunSpec) -> Path:
    return journal / f"{index:07d}-{spec_key(spec)}.json"


def _write_part(path: Path, row: dict) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps(row))


def run_sweep(
    specs: Sequence[RunSpec],
    out_path: str | os.PathLike,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], Iterable] | None = None,
) -> list[dict]:
    """Run the specs not yet in the journal, then write all rows to ``out_path`` (CSV or Parquet).

    Args:
        progress: ``progress(total, done)`` returns an object with ``update(n)``
            (a tqdm bar, for example), or None.
    """
    out_path = Path(out_path)
    client = _dask_client(scheduler) if scheduler is not None else None
    journal = _journal_dir(out_path)
    journal.mkdir(parents=True, exist_ok=True)
    todo = [i for i, spec in enumerate(specs) if not _part_path(journal, i, spec).exists()]
    bar = progress(len(specs), len(specs) - len(todo)) if progress else None

    def finished(index: int, row: dict) -> None:
        _write_part(_part_path(journal, index, specs[index]), row)
        if bar is not None:
            bar.update(1)

    chunks = [todo[i : i + CHUNK_SIZE] for i in range(0, len(todo), CHUNK_SIZE)]
    work = [[specs[i] for i in chunk] for chunk in chunks]
    if client is not None:
        with client:
            _run_dask(chunks, work, client, finished)
    elif workers > 1 and len(chunks) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_cases, specs_): chunk for chunk, specs_ in zip(chunks, work, strict=True)}
            for future in as_completed(futures):
                for index, row in zip(futures[future], future.result(), strict=True):
                    finished(index, row)
    else:
        for chunk, specs_ in zip(chunks, work, strict=True):
            for index, row in zip(chunk, run_cases(specs_), strict=True):
                finished(index, row)
    if bar is not None and hasattr(bar, "close"):
        bar.close()

    rows = [json.loads(_part_path(journal, i, spec).read_text()) for i, spec in enumerate(specs)]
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


def _run_dask(chunks: Sequence[Sequence[int]], work: Sequence[Sequence[RunSpec]], client, finished) -> None:
    from distributed import as_completed as dask_completed

    futures = client.map(run_cases, work, pure=False)
    by_key = {future.key: chunk for future, chunk in zip(futures, chunks, strict=True)}
    for future in dask_completed(futures):
        for index, row in zip(by_key[future.key], future.result(), strict=True):
            finished(index, row)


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
