"""Writing results: whole files or nothing, and the run summary."""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import signal
import tempfile
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """SIGTERM (a plain ``kill``, a batch scheduler's stop) stops the work as SIGINT does, a KeyboardInterrupt in
    the main thread, also where the process was started with SIGINT ignored (a script's background job, a test
    runner's worker): every output is then left whole or not at all, and a sweep keeps its journal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:  # a handler not set from Python (an embedding host's) reads as None: the default is what is left
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def ignoring_interrupts() -> Iterator[None]:
    """SIGINT and SIGTERM ignored by Python in the main thread while clean-up runs (a mask would not do: a signal
    the other threads take still raises in the main one), then their handlers back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {number: signal.signal(number, signal.SIG_IGN) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:  # a handler not set from Python reads as None: the default is what is left
        for number, handler in previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)


def check_output_folder(name: str, path: str | os.PathLike) -> Path:
    """``check_output`` for a folder outputs are written into, existing or new."""
    if not str(path).strip():
        raise ParameterError(name, str(path), "a non-empty directory path")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(name, str(path), "a directory (existing or new)")
    check_output(name, path / "summary.csv", (".csv",)) if path.is_dir() else check_output(name, path)
    return path


def check_output(
    name: str,
    path: str | os.PathLike,
    suffixes: Sequence[str] | None = None,
    inputs: Mapping[str, str | os.PathLike | None] | None = None,
) -> Path:
    """Fail before any work if ``path`` is empty, has the wrong extension, cannot be written or is one of the
    run's ``inputs`` (option name: path; an input is never overwritten).

    The folder is tried by creating (and removing) a file in it, so that a folder
    that looks writable but is not (read-only mount, full disk, ACLs) is found now.
    """
    if not str(path).strip():
        raise ParameterError(name, str(path), "a non-empty file path")
    path = Path(path)
    for input_name, input_path in (inputs or {}).items():
        if input_path is not None and str(input_path).strip() and _same_file(path, Path(input_path)):
            raise ParameterError(name, str(path), f"a file other than the --{input_name.replace('_', '-')} input")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise ParameterError(name, str(path), "a file ending in " + " or ".join(suffixes))
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir() or not folder.is_dir():
        raise ParameterError(name, str(path), "a file path in an existing, writable directory")
    try:
        handle, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=folder)
    except OSError as error:
        raise ParameterError(name, str(path), f"a file path in a writable directory ({error.strerror})") from None
    os.close(handle)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def output_lock(name: str, path: str | os.PathLike) -> Iterator[None]:
    """Own ``path`` for the block: a lock file beside it (``<path>.lock``, holding this process's id), held with
    ``flock`` (released by the system if the process dies), removed at the end. A second process asking for the
    same output is refused in one line naming the process that holds it."""
    import fcntl

    lock_path = Path(path).with_name(Path(path).name + ".lock")
    while True:
        handle = open(lock_path, "a+")  # noqa: SIM115 - held for the block
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise ParameterError(
                name, str(path), f"an output no other process is writing (process {holder} holds {lock_path})"
            ) from None
        # The holder before may have removed the file between our open and our lock: lock the file on disk.
        try:
            same = os.stat(lock_path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        handle.close()
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        yield
    finally:
        lock_path.unlink(missing_ok=True)
        handle.close()


def _same_file(a: Path, b: Path) -> bool:
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return a.resolve() == b.resolve()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    A run killed at any moment leaves either the previous complete file or
    nothing under the final name.
    """
    path = Path(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 would outlive the rename
    try:
        yield Path(temporary)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


ROW_GROUP_ROWS = 65_536
"""Rows per Parquet row group and per CSV write: the file's layout depends only on its rows, never on the
chunks they arrived in, so a streamed file is the same bytes as one written whole."""


class ColumnWriter:
    """Stream equal-length columns to CSV (or Parquet, by extension) in chunks, atomically.

    ``append`` takes a chunk (name -> array, the same names each time); rows are
    written in blocks of ``ROW_GROUP_ROWS``, so the bytes do not depend on how the
    rows were chunked. Use as a context manager: the file appears under its name
    only when the block exits normally. A non-finite value raises ``ValueError``
    and leaves nothing.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.names: list[str] | None = None
        self.pending: list[np.ndarray] = []
        self.pending_rows = 0
        self.rows = 0
        self._parquet_writer = None
        self._file = None

    def __enter__(self) -> ColumnWriter:
        self._atomic = atomic_path(self.path)
        self._temporary = self._atomic.__enter__()
        return self

    def append(self, columns: Mapping[str, np.ndarray]) -> None:
        _check_finite_columns(columns)
        if self.names is None:
            self.names = list(columns)
        elif list(columns) != self.names:
            raise ValueError(f"chunk columns {list(columns)} differ from {self.names}")
        block = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
        self.pending.append(block)
        self.pending_rows += len(block)
        while self.pending_rows >= ROW_GROUP_ROWS:
            self._flush(ROW_GROUP_ROWS)

    def _flush(self, rows: int) -> None:
        table = np.concatenate(self.pending) if len(self.pending) > 1 else self.pending[0]
        block, rest = table[:rows], table[rows:]
        self.pending = [rest] if len(rest) else []
        self.pending_rows = len(rest)
        self.rows += len(block)
        if _is_parquet(self.path):
            import pyarrow as pa
            import pyarrow.parquet as pq

            batch = pa.table({name: block[:, i] for i, name in enumerate(self.names)})
            if self._parquet_writer is None:
                self._parquet_writer = pq.ParquetWriter(self._temporary, batch.schema)
            self._parquet_writer.write_table(batch, row_group_size=ROW_GROUP_ROWS)
            return
        if self._file is None:
            self._file = open(self._temporary, "w")  # noqa: SIM115 - closed in __exit__
            self._file.write(",".join(self.names) + "\n")
        np.savetxt(self._file, block, fmt="%.12g", delimiter=",")

    def __exit__(self, kind, error, trace) -> None:
        try:
            try:
                if kind is None:
                    if self.names is None:
                        raise ValueError("no rows to write")
                    if self.pending_rows:
                        self._flush(self.pending_rows)
            finally:
                if self._parquet_writer is not None:
                    self._parquet_writer.close()
                if self._file is not None:
                    self._file.close()
        except BaseException as failed:  # the last rows or the close failed (a full disk): nothing is kept
            self._atomic.__exit__(type(failed), failed, failed.__traceback__)
            raise
        self._atomic.__exit__(kind, error, trace)


def _check_finite_columns(columns: Mapping[str, np.ndarray]) -> None:
    bad = [name for name, values in columns.items() if not np.all(np.isfinite(values))]
    if bad:
        raise ValueError(f"refusing to write non-finite values in columns {bad}")


def _is_parquet(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() == ".parquet"


def _write_parquet(path: str | os.PathLike, table) -> None:
    import pyarrow.parquet as pq

    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)


def write_columns(path: str | os.PathLike, columns: Mapping[str, np.ndarray]) -> None:
    """Write a run's columns as CSV, or as Parquet for a ``.parquet`` path; never a non-finite value."""
    with ColumnWriter(path) as writer:
        writer.append(columns)


def check_finite_rows(rows: Sequence[Mapping[str, object]]) -> None:
    """Refuse rows holding a non-finite float: no NaN is ever written."""
    for row in rows:
        if any(isinstance(v, float) and not math.isfinite(v) for v in row.values()):
            raise ValueError(f"refusing to write non-finite values in row {dict(row)}")


def write_rows(path: str | os.PathLike, rows: Sequence[Mapping[str, object]]) -> None:
    """Write rows of mixed values as CSV with a header, or as Parquet for a ``.parquet`` path, atomically.

    CSV floats are written with ``repr`` so they read back exactly; a non-finite
    float is refused. Strings are quoted only where CSV needs it.
    """
    if not rows:
        raise ValueError("no rows to write")
    check_finite_rows(rows)
    if _is_parquet(path):
        import pyarrow as pa

        _write_parquet(path, pa.Table.from_pylist(list(rows)))
        return
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in row.items()} for row in rows)
    with atomic_path(path) as temporary:
        temporary.write_text(buffer.getvalue())
