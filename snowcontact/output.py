"""Writing results: whole files or nothing, and the run summary."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from snowcontact.errors import ParameterError


def check_writable(name: str, path: str | os.PathLike) -> Path:
    """Fail before any work if ``path`` cannot be written."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir() or not folder.is_dir() or not os.access(folder, os.W_OK):
        raise ParameterError(name, str(path), "a file path in an existing, writable directory")
    return path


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


def write_csv(path: str | os.PathLike, columns: Mapping[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV with a header, atomically.

    Raises ``ValueError`` rather than writing a non-finite number.
    """
    table = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    if not np.all(np.isfinite(table)):
        bad = [name for name, v in columns.items() if not np.all(np.isfinite(v))]
        raise ValueError(f"refusing to write non-finite values in columns {bad}")
    with atomic_path(path) as temporary:
        np.savetxt(temporary, table, fmt="%.12g", delimiter=",", header=",".join(columns), comments="")


@dataclass(frozen=True)
class RunMetrics:
    """Scalar measures of one run (model-notes section 7).

    Attributes:
        normal_force_variation_n: max - min of the normal force, N.
        min_normal_force_n: smallest normal force (0 means wheel lift-off), N.
        peak_body_accel_mps2: largest |body acceleration|, m/s^2.
        body_accel_variation_mps2: max - min of body acceleration, m/s^2.
        max_sinkage_m: deepest rut under the wheel, m.
    """

    normal_force_variation_n: float
    min_normal_force_n: float
    peak_body_accel_mps2: float
    body_accel_variation_mps2: float
    max_sinkage_m: float

    @classmethod
    def of(cls, normal_force_n, body_accel_mps2, sinkage_m) -> RunMetrics:
        return cls(
            normal_force_variation_n=float(np.ptp(normal_force_n)),
            min_normal_force_n=float(np.min(normal_force_n)),
            peak_body_accel_mps2=float(np.max(np.abs(body_accel_mps2))),
            body_accel_variation_mps2=float(np.ptp(body_accel_mps2)),
            max_sinkage_m=float(np.max(sinkage_m)),
        )
