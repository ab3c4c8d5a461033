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
import math
import multiprocessing
import multiprocessing.connection
import os
import queue
import shutil
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError, check_workers
from snowcontact.models import MODELS
from snowcontact.output import atomic_path, ignoring_interrupts, interruptible, output_lock, write_rows
from snowcontact.quarter_car import simulate_quarter_car_batch
from snowcontact.ride import CrossingMetrics, RunTally
from snowcontact.run_spec import SWEEP_FIELDS, RunSpec
from snowcontact.validity import validity_warnings
from snowcontact.vehicles import vehicle

METRIC_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(CrossingMetrics))
SPEC_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RunSpec))
MAX_RANGE_VALUES = 100_000
MAX_GRID_SCENARIOS = 200_000
"""Most scenarios of one sweep: 20 times the 10,000-crossing benchmark, some hours on two workers; each
scenario is checked before any runs, so a larger grid would wait long in silence."""
DASK_NO_WORKERS_S = 30.0
"""How long a Dask cluster may have no workers before the sweep stops and says so, s (a worker restarting
after a crash takes a few seconds)."""
DASK_POLL_S = 0.2
"""How often the sweep looks at the Dask chunks and workers, s."""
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
            if not (step > 0 and stop >= start):
                raise ParameterError(name, text, "start:stop:step with step > 0, stop >= start")
            if (stop - start) / step > MAX_RANGE_VALUES:
                count_text = f"{(stop - start) / step + 1:,.0f}"
                raise ParameterError(name, text, f"a range of at most {MAX_RANGE_VALUES:,} values ({count_text} here)")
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


def settings_of(spec: RunSpec) -> dict:
    """Every field of the spec by name, in field order: ``asdict`` without its deep copy (ten times faster over
    a 10,000-scenario grid), which ``RunSpec``'s plain values do not need."""
    return {name: getattr(spec, name) for name in SPEC_FIELDS}


def part_paths(journal: Path, specs: Sequence[RunSpec]) -> list[Path]:
    """Each scenario's journal file: its grid index and a hash of every input, a terrain file's contents too.

    A journal entry is so only reused for the same scenario; each terrain file is read once.
    """
    contents: dict[str, bytes] = {}
    paths = []
    for index, spec in enumerate(specs):
        payload = json.dumps(settings_of(spec), sort_keys=True).encode()
        if spec.terrain_file is not None:
            if spec.terrain_file not in contents:
                contents[spec.terrain_file] = Path(spec.terrain_file).read_bytes()
            payload += contents[spec.terrain_file]
        paths.append(journal / f"{index:07d}-{hashlib.sha256(payload).hexdigest()[:16]}.json")
    return paths


def row_of(spec: RunSpec, run: RunTally) -> dict:
    """Every setting of the run, its metrics, and its validity warnings ("; "-joined, empty if none)."""
    metrics = run.metrics()
    derived = {"static_ground_pressure_kpa": run.scenario.corner.static_ground_pressure_pa / 1e3}
    warnings = "; ".join(validity_warnings(run, metrics))
    return {**settings_of(spec), **derived, **metrics.as_dict(), "warnings": warnings}


def run_case(spec: RunSpec) -> dict:
    """The row of one scenario: what ``snowcontact run`` of the same spec gives."""
    return row_of(spec, spec.tally())


def run_cases(specs: Sequence[RunSpec]) -> list[dict]:
    """Rows of several scenarios: analytic quarter-cars on elastic snow go through one batch."""
    batch = [
        i for i, spec in enumerate(specs) if MODELS[spec.model].batches_elastic_runs and spec.snow_memory == "elastic"
    ]
    rows: dict[int, dict] = {}
    if batch:
        results = simulate_quarter_car_batch([specs[i].resolve().scenario for i in batch])
        rows.update({i: row_of(specs[i], RunTally.of(result)) for i, result in zip(batch, results, strict=True)})
    return [rows[i] if i in rows else run_case(spec) for i, spec in enumerate(specs)]


def build_grid(base: RunSpec, values: dict[str, Sequence]) -> list[RunSpec]:
    """Every combination of ``values`` (lists for ``SWEEP_FIELDS``) over ``base``, in a fixed order.

    Each is validated before any work; a speed left to its default is written as
    the bump's test speed, a profile left to its default as the one used, an
    obstacle left to its default as ``bump1``.
    """
    names = [name for name in SWEEP_FIELDS if name in values]
    for name in values:
        if name not in SWEEP_FIELDS:
            raise ParameterError(name, values[name], "a single value (lists only for " + ", ".join(SWEEP_FIELDS) + ")")
        if not values[name]:
            raise ParameterError(name, values[name], "at least one value")
    size = math.prod(len(values[name]) for name in names)
    if size > MAX_GRID_SCENARIOS:
        counts = " x ".join(f"{len(values[name])} {name}" for name in names if len(values[name]) > 1)
        largest = max(names, key=lambda name: len(values[name]))
        raise ParameterError(
            largest,
            f"{len(values[largest])} values",
            f"a grid of at most {MAX_GRID_SCENARIOS:,} scenarios ({counts} = {size:,}: fewer values or coarser steps)",
        )
    specs = []
    for combination in itertools.product(*(values[name] for name in names)):
        spec = replace(base, **dict(zip(names, combination, strict=True)))
        scenario = spec.resolve("streamed").scenario  # a case is a tally (``run_case``): its rows are never held
        resolved = {"speed_kmh": scenario.speed_kmh, "profile": scenario.profile}
        if spec.obstacle is None and not spec.chirp and spec.iso_road is None and spec.terrain_file is None:
            resolved["obstacle"] = "bump1"
        specs.append(replace(spec, **resolved))
    return specs


def _journal_dir(out_path: Path) -> Path:
    return out_path.with_name(out_path.name + ".parts")


def _write_part(path: Path, row: dict) -> None:
    """A journal entry: the row under its scenario's key (the entry's file name), checked on resume."""
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps({"key": path.stem, "row": row}))


class SweepInterrupted(Exception):
    """A sweep stopped by SIGINT or SIGTERM; what finished is in the journal."""

    def __init__(self, kept: int, total: int) -> None:
        super().__init__(f"stopped: {kept} of {total} scenarios kept; run the same command to resume")
        self.kept, self.total = kept, total


class SweepWorkerFailed(RuntimeError):
    """A worker died or raised while running some scenarios; names them."""


RESULTS_POLL_S = 0.5
"""How often the sweep looks at its workers while it waits for results."""


def worker_start() -> None:
    """Worker process set-up: interrupts are the parent's to handle, and a worker never outlives it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    parent = multiprocessing.parent_process()

    def exit_with_parent() -> None:
        multiprocessing.connection.wait([parent.sentinel])  # ready once the parent process is gone
        os._exit(1)  # nobody will collect this worker's results

    if parent is not None:
        threading.Thread(target=exit_with_parent, daemon=True).start()


def _run_chunk(item: tuple[list[int], list[RunSpec]]) -> tuple[list[int], list[dict]]:
    indices, specs = item
    try:
        return indices, run_cases(specs)
    except Exception as error:
        raise SweepWorkerFailed(_failure_text(indices, specs, f"{type(error).__name__}: {error}")) from None


def _failure_text(indices: Sequence[int], specs: Sequence[RunSpec], reason: str) -> str:
    cases = "; ".join(spec.label for spec in specs)
    return f"scenarios {indices[0]}-{indices[-1]} failed ({reason}): {cases}"


def _worker_loop(tasks, results) -> None:
    """A worker process: take chunks until the None sentinel, say which one it starts, send its rows."""
    worker_start()
    for item in iter(tasks.get, None):
        results.put(("started", os.getpid(), item[0], None))
        try:
            results.put(("done", os.getpid(), *_run_chunk(item)))
        except SweepWorkerFailed as error:
            results.put(("failed", os.getpid(), item[0], str(error)))


def _journal_rows(parts: Sequence[Path], specs: Sequence[RunSpec]) -> tuple[dict[int, dict], int]:
    """The journalled rows by index, and how many entries were damaged (removed: they are recomputed): cut
    short, not this scenario's (another key, or settings other than the spec's: a copied entry), or holding a
    NaN or infinity, which no finished scenario writes."""
    expected = set(SPEC_FIELDS) | set(METRIC_COLUMNS)
    rows, damaged = {}, 0
    for index, path in enumerate(parts):
        if not path.exists():
            continue
        try:
            entry = json.loads(path.read_text())
            row = entry.get("row") if isinstance(entry, dict) and entry.get("key") == path.stem else None
            if not isinstance(row, dict) or not expected <= set(row):
                raise ValueError("incomplete row, or another scenario's")
            settings = json.loads(json.dumps(settings_of(specs[index])))  # as the entry holds them
            if any(row[name] != value for name, value in settings.items()):
                raise ValueError("another scenario's row")
            if any(isinstance(value, float) and not math.isfinite(value) for value in row.values()):
                raise ValueError("a value no finished scenario writes")  # NaN or inf: edited, or decayed
        except (ValueError, OSError):
            path.unlink(missing_ok=True)
            damaged += 1
            continue
        rows[index] = row
    return rows, damaged


def run_sweep(
    specs: Sequence[RunSpec],
    out_path: str | os.PathLike,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run the specs not yet in the journal, then write all rows to ``out_path`` (CSV or Parquet).

    Args:
        workers: local worker processes (>= 1), unless ``scheduler`` (a Dask scheduler's address) is given.
        progress: ``progress(done, total)``, called as scenarios finish (the journal's first), or None.
        notice: called with one line for things the user should know (damaged
            journal entries found and recomputed).

    Raises:
        SweepInterrupted: SIGINT or SIGTERM; workers are stopped at once, the
            journal keeps what finished.
        SweepWorkerFailed: a worker died or raised, naming its scenarios.
    """
    check_workers(workers)
    out_path = Path(out_path)
    with output_lock("out", out_path):  # the journal is this sweep's alone while it runs
        return _run_sweep(specs, out_path, workers, scheduler, progress, notice)


def _run_sweep(specs, out_path: Path, workers: int, scheduler, progress, notice) -> list[dict]:
    client = _dask_client(scheduler) if scheduler is not None else None
    journal = _journal_dir(out_path)
    journal.mkdir(parents=True, exist_ok=True)
    parts = part_paths(journal, specs)
    rows, damaged = _journal_rows(parts, specs)
    if damaged and notice is not None:
        notice(f"{damaged} damaged journal entries in {journal} are recomputed")
    todo = [i for i in range(len(specs)) if i not in rows]
    if progress is not None:
        progress(len(rows), len(specs))

    def finished(index: int, row: dict) -> None:
        _write_part(parts[index], row)
        rows[index] = row
        if progress is not None:
            progress(len(rows), len(specs))

    size = max(1, min(CHUNK_SIZE, math.ceil(len(todo) / workers)))  # small sweeps use every worker
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    work = [(chunk, [specs[i] for i in chunk]) for chunk in chunks]
    try:
        with interruptible():
            if client is not None:

                def lost() -> str:
                    return (
                        f"the Dask scheduler at {scheduler} has had no workers for {DASK_NO_WORKERS_S:g} s: "
                        f"{len(rows)} of {len(specs)} scenarios are kept in {journal}; start workers and run the "
                        "same command to resume"
                    )

                with client:
                    _run_dask(work, client, finished, lost)
            elif workers > 1 and len(chunks) > 1:
                _run_processes(work, workers, finished)
            else:
                for chunk, chunk_specs in work:
                    for index, row in zip(chunk, run_cases(chunk_specs), strict=True):
                        finished(index, row)
    except KeyboardInterrupt:
        raise SweepInterrupted(len(rows), len(specs)) from None
    ordered = [rows[i] for i in range(len(specs))]
    write_rows(out_path, ordered)
    shutil.rmtree(journal)
    return ordered


def _warm_up(specs: Sequence[RunSpec]) -> None:
    """Compile here, once, what each forked worker would otherwise compile for itself before its first MuJoCo run
    (the native callback, each vehicle's solref): it inherits them. Seconds of every worker's CPU."""
    from snowcontact.multibody.scenes import warm_up

    first_of = {(spec.model, spec.vehicle, spec.ground_pressure_kpa): spec for spec in specs}
    for spec in first_of.values():
        if MODELS[spec.model].multibody:
            warm_up(spec.model, vehicle(spec.vehicle, spec.ground_pressure_kpa))


def _run_processes(work, workers: int, finished) -> None:
    """Chunks on worker processes; an interrupt, a failure or a dead worker stops them all at once.

    Workers are plain ``multiprocessing.Process`` objects so that a worker killed by
    the system is noticed (``is_alive``) and named with the scenarios it ran, and so
    that stopping them is ``terminate`` and nothing else.
    """
    if multiprocessing.get_start_method() == "fork":
        _warm_up([spec for _, chunk_specs in work for spec in chunk_specs])
    tasks, results = multiprocessing.Queue(), multiprocessing.Queue()
    # At exit nothing waits for the tasks' feeder thread: stopped workers leave it blocked on a full pipe forever
    # (a sweep interrupted twice, as timeout(1) signals the process and its group, hung so at exit).
    tasks.cancel_join_thread()
    count = min(workers, len(work))
    for item in [*work, *[None] * count]:
        tasks.put(item)
    processes = [multiprocessing.Process(target=_worker_loop, args=(tasks, results), daemon=True) for _ in range(count)]
    for process in processes:
        process.start()
    specs_of = {tuple(chunk): chunk_specs for chunk, chunk_specs in work}
    running: dict[int, list[int]] = {}
    remaining = len(work)
    try:
        while remaining:
            try:
                kind, pid, chunk, payload = results.get(timeout=RESULTS_POLL_S)
            except queue.Empty:
                for process in processes:
                    if process.exitcode not in (None, 0):
                        chunk = running.get(process.pid)
                        reason = f"worker process {process.pid} died with exit code {process.exitcode}"
                        if chunk is None:
                            raise SweepWorkerFailed(reason) from None
                        raise SweepWorkerFailed(_failure_text(chunk, specs_of[tuple(chunk)], reason)) from None
                continue
            if kind == "started":
                running[pid] = chunk
            elif kind == "failed":
                raise SweepWorkerFailed(payload)
            else:
                running.pop(pid, None)
                remaining -= 1
                for index, row in zip(chunk, payload, strict=True):
                    finished(index, row)
    finally:
        # A second Ctrl-C or SIGTERM must not break the clean-up; chunks left in the queues are dropped.
        with ignoring_interrupts():
            for process in processes:
                process.terminate()
            for process in processes:
                process.join()
            for channel in (tasks, results):
                channel.close()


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


def _run_dask(work, client, finished, lost) -> None:
    """The chunks on the Dask cluster, each finished as it comes back. A cluster with no workers for
    ``DASK_NO_WORKERS_S`` (all lost: killed, out of memory, their machines gone) stops the sweep with
    ``lost()``'s line; workers that come back within it resume the work."""
    futures = client.map(_run_chunk, work, pure=False)
    by_key = {future.key: item for future, item in zip(futures, work, strict=True)}
    pending = set(futures)
    without_workers_since = None
    try:
        while pending:
            done = [future for future in pending if future.done()]
            for future in done:
                pending.discard(future)
                try:
                    chunk, chunk_rows = future.result()
                except SweepWorkerFailed:
                    raise
                except Exception as error:  # the worker died (KilledWorker) or the cluster failed
                    chunk, chunk_specs = by_key[future.key]
                    raise SweepWorkerFailed(
                        _failure_text(chunk, chunk_specs, f"on the Dask cluster: {type(error).__name__}: {error}")
                    ) from None
                for index, row in zip(chunk, chunk_rows, strict=True):
                    finished(index, row)
            if done:
                continue
            if client.scheduler_info().get("workers"):
                without_workers_since = None
            elif without_workers_since is None:
                without_workers_since = time.monotonic()
            elif time.monotonic() - without_workers_since > DASK_NO_WORKERS_S:
                raise SweepWorkerFailed(lost())
            time.sleep(DASK_POLL_S)
    finally:
        client.cancel(futures)
