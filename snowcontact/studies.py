"""Study results that can be recomputed from the studies' own CSV outputs.

An experiment (``experiments/s*.py``) writes its runs as CSV files and returns
``Measure`` objects: each names a metric and the CSV columns it is computed
from. ``evaluate`` computes the value from those files, so every number in a
summary is reproducible from the outputs beside it. ``reproduce`` runs every
experiment and writes ``summary.csv``, ``summary.md`` and an index.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import signal

from snowcontact.output import atomic_path, write_columns, write_rows
from snowcontact.result import Result, nrmse


def _experiments_dir() -> Path:
    installed = importlib.util.find_spec("snowcontact.experiments")
    if installed is not None:
        return Path(next(iter(installed.submodule_search_locations)))
    return Path(__file__).resolve().parent.parent / "experiments"  # a source tree on sys.path, not installed


EXPERIMENTS_DIR = _experiments_dir()
"""The study scripts: ``experiments/`` of the source tree, installed as ``snowcontact.experiments``."""
PSD_BAND_HZ = (1.25, 14.0)
"""Band of the report's body-acceleration PSD (section 5)."""
LOW_FREQUENCY_LIMIT_HZ = 8.0
"""The report's "lower frequencies": below 8 Hz (section 6)."""
WHEEL_HOP_SEARCH_HZ = (6.0, 14.0)
"""Band searched for the unsprung resonance peak."""


def _ptp(values: np.ndarray) -> float:
    return float(np.ptp(values))


def reduction_percent(bare: np.ndarray, snow: np.ndarray) -> float:
    """1 - snow / bare of the peak-to-peak variation, % ([N] section 7)."""
    return 100.0 * (1.0 - np.ptp(snow) / np.ptp(bare))


def _nrmse_percent(value: np.ndarray, reference: np.ndarray) -> float:
    return 100.0 * nrmse(value, reference)


def welch_psd(time_s: np.ndarray, accel: np.ndarray, resolution_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD with 50 % overlap and Hann windows (MATLAB pwelch's defaults), (Hz, (m/s^2)^2/Hz)."""
    sample_hz = 1.0 / float(np.mean(np.diff(time_s)))
    segment = min(round(sample_hz / resolution_hz), accel.size)
    return signal.welch(accel, fs=sample_hz, nperseg=segment, noverlap=segment // 2)


def band_mask(frequency: np.ndarray, low: float, high: float) -> np.ndarray:
    return (frequency >= low) & (frequency <= high)


def _attenuation_db(bare_t, bare_a, snow_t, snow_a, resolution_hz, low_hz, high_hz) -> float:
    """Mean of 10 log10(PSD_snow / PSD_bare) over a band, dB (negative: attenuated)."""
    frequency, bare = welch_psd(bare_t, bare_a, resolution_hz)
    _, snow = welch_psd(snow_t, snow_a, resolution_hz)
    band = band_mask(frequency, low_hz, high_hz)
    return float(np.mean(10 * np.log10(snow[band] / bare[band])))


def wheel_hop_frequency_hz(time_s, ground_m, wheel_z_m, resolution_hz) -> float:
    """Peak of the ground-to-wheel transfer function |H1| = |CSD| / PSD (Welch) in the wheel-hop band, Hz.

    The chirp's PSD ripples with the segments, so the resonance is read from
    the transfer function, which divides the input's spectrum out.
    """
    sample_hz = 1.0 / float(np.mean(np.diff(time_s)))
    segment = min(round(sample_hz / resolution_hz), ground_m.size)
    frequency, cross = signal.csd(ground_m, wheel_z_m, fs=sample_hz, nperseg=segment, noverlap=segment // 2)
    _, auto = signal.welch(ground_m, fs=sample_hz, nperseg=segment, noverlap=segment // 2)
    band = band_mask(frequency, *WHEEL_HOP_SEARCH_HZ)
    return float(frequency[band][np.argmax(np.abs(cross[band]) / auto[band])])


def psd_peak_frequency_hz(time_s, accel, resolution_hz) -> float:
    """Frequency of the body-acceleration PSD's peak in the wheel-hop band, Hz (the report's reading, section 5)."""
    frequency, psd = welch_psd(time_s, accel, resolution_hz)
    band = band_mask(frequency, *WHEEL_HOP_SEARCH_HZ) & band_mask(frequency, *PSD_BAND_HZ)
    return float(frequency[band][np.argmax(psd[band])])


METRICS: dict[str, Callable[..., float]] = {
    "ptp": _ptp,
    "max": lambda v: float(np.max(v)),
    "first": lambda v: float(v[0]),
    "min": lambda v: float(np.min(v)),
    "min_kmh": lambda v: float(np.min(v)) * 3.6,  # of a speed in m/s
    "max_abs": lambda v: float(np.max(np.abs(v))),
    "reduction_percent": reduction_percent,
    "nrmse_percent": _nrmse_percent,
    "ratio_percent": lambda a, b: 100.0 * (float(np.max(np.abs(a))) / float(np.max(np.abs(b))) - 1.0),
    "attenuation_low_db": lambda bt, ba, st, sa, res: _attenuation_db(
        bt, ba, st, sa, res, PSD_BAND_HZ[0], LOW_FREQUENCY_LIMIT_HZ
    ),
    "attenuation_14hz_db": lambda bt, ba, st, sa, res: _attenuation_db(bt, ba, st, sa, res, 14.0 - res, 14.0),
    "resonance_shift_hz": lambda bt, bg, bw, st, sg, sw, res: (
        wheel_hop_frequency_hz(st, sg, sw, res) - wheel_hop_frequency_hz(bt, bg, bw, res)
    ),
    "wheel_hop_frequency_hz": wheel_hop_frequency_hz,
    "psd_resonance_shift_hz": lambda bt, ba, st, sa, res: (
        psd_peak_frequency_hz(st, sa, res) - psd_peak_frequency_hz(bt, ba, res)
    ),
}
"""How a measure is computed: each takes the listed CSV columns (and constants)."""


@dataclass(frozen=True)
class Measure:
    """One number a study reports, and how to recompute it from its CSV outputs.

    Attributes:
        study: study id (``S1`` ...).
        quantity: what it is, in words.
        unit: its unit.
        metric: key of ``METRICS``.
        inputs: (CSV file relative to the study folder, column) per metric argument.
        constants: further numeric arguments of the metric.
        report_value: the report's value, where it gives one.
        assumptions: readings and assumptions behind the number.
    """

    study: str
    quantity: str
    unit: str
    metric: str
    inputs: tuple[tuple[str, str], ...]
    constants: tuple[float, ...] = ()
    report_value: float | None = None
    assumptions: str = ""


@dataclass(frozen=True)
class Row:
    """A measure with its value."""

    measure: Measure
    value: float
    folder: Path = field(repr=False)

    @property
    def difference(self) -> float | None:
        if self.measure.report_value is None:
            return None
        return self.value - self.measure.report_value


@functools.lru_cache(maxsize=64)
def _read_csv_columns(path: Path, modified_ns: int) -> dict[str, np.ndarray]:
    table = np.genfromtxt(path, delimiter=",", names=True)
    return {name: np.asarray(table[name], dtype=float) for name in table.dtype.names}


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by ``output.write_columns`` (cached per file version)."""
    path = Path(path)
    return _read_csv_columns(path, path.stat().st_mtime_ns)


def evaluate(measure: Measure, folder: Path) -> Row:
    """The measure's value, computed from the CSV files in ``folder``."""
    arrays = [read_columns(folder / file)[column] for file, column in measure.inputs]
    value = METRICS[measure.metric](*arrays, *measure.constants)
    if not math.isfinite(value):
        raise ValueError(f"{measure.study} {measure.quantity}: non-finite value {value}")
    return Row(measure, value, folder)


ROW_FIELDS = ("study", "quantity", "unit", "value", "report_value", "difference", "assumptions")


def _row_values(row: Row) -> list[str]:
    m = row.measure
    report = "" if m.report_value is None else f"{m.report_value:.6g}"
    difference = "" if row.difference is None else f"{row.difference:.6g}"
    return [m.study, m.quantity, m.unit, f"{row.value:.6g}", report, difference, m.assumptions]


def write_rows_csv(path: Path, rows: Sequence[Row]) -> None:
    write_rows(path, [dict(zip(ROW_FIELDS, _row_values(row), strict=True)) for row in rows])


def write_summary_markdown(path: Path, rows: Sequence[Row], artefacts: Sequence[Path], root: Path) -> None:
    """summary.md: a section per study in study order, its assumptions stated once (a row's own addition, where
    it has one, in its note), then its figures and recordings."""
    lines = [
        "# snowcontact: the report's studies reproduced",
        "",
        "Every value is computed from the CSV files in the study folders (`snowcontact.studies.evaluate`).",
        "Report values are given where the report states one; its withheld section-5 results are not guessed.",
    ]
    studies: dict[str, list[Row]] = {}
    for row in rows:
        studies.setdefault(row.measure.study, []).append(row)
    columns = ("quantity", "unit", "value", "report_value", "difference", "note")
    for study in sorted(studies, key=_study_number):
        study_rows = studies[study]
        clauses = [row.measure.assumptions.split("; ") if row.measure.assumptions else [] for row in study_rows]
        shared = 0  # the leading clauses every row states
        while all(len(c) > shared for c in clauses) and len({c[shared] for c in clauses}) == 1:
            shared += 1
        common = "; ".join(clauses[0][:shared])
        lines += ["", f"## {study}", "", f"Assumptions: {common}." if common else "", ""]
        lines += ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        for row, row_clauses in zip(study_rows, clauses, strict=True):
            values = [*_row_values(row)[1:6], "; ".join(row_clauses[shared:])]
            lines.append("| " + " | ".join(v.replace("|", "/") for v in values) + " |")
        folder_artefacts = [a for a in artefacts if study_rows[0].folder in a.parents]
        if folder_artefacts:
            lines += ["", "Figures and recordings:", ""]
            for artefact in folder_artefacts:
                relative = artefact.relative_to(root).as_posix()
                png = artefact.suffix == ".png"
                lines.append(f"- ![{relative}]({relative})" if png else f"- [{relative}]({relative})")
    with atomic_path(path) as temporary:
        temporary.write_text("\n".join(lines) + "\n")


def load_experiment(path: Path):
    """Import an experiment script as a module."""
    spec = importlib.util.spec_from_file_location(f"snowcontact_experiments.{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _study_number(name: str) -> int:
    """The number of a study's name or script (``S10``, ``s2_s4_bumps.py``): studies sort by it, S2 before S10."""
    return int(re.match(r"[sS](\d+)", name).group(1))


def experiment_paths() -> list[Path]:
    return sorted(EXPERIMENTS_DIR.glob("s[0-9]*.py"), key=lambda path: _study_number(path.name))


def run_experiment(module, out_dir: Path, quick: bool) -> list[Row]:
    """Run one experiment into ``out_dir / module.STUDY_DIR``; rows from its CSV outputs."""
    folder = out_dir / module.STUDY_DIR
    folder.mkdir(parents=True, exist_ok=True)
    measures = module.run(folder, quick=quick)
    rows = [evaluate(measure, folder) for measure in measures]
    write_rows_csv(folder / "rows.csv", rows)
    return rows


def reproduce(out_dir: Path, quick: bool, progress: Callable[[int, int], None] | None = None) -> list[Row]:
    """Run every experiment, then write summary.csv, summary.md and the figure index; ``progress(done, total)``
    before each study and after the last."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[Row] = []
    paths = experiment_paths()
    for done, path in enumerate(paths):
        if progress is not None:
            progress(done, len(paths))
        rows += run_experiment(load_experiment(path), out_dir, quick)
    if progress is not None:
        progress(len(paths), len(paths))
    write_rows_csv(out_dir / "summary.csv", rows)
    artefacts = sorted(p for p in out_dir.rglob("*") if p.suffix in (".png", ".rrd"))
    write_summary_markdown(out_dir / "summary.md", rows, artefacts, out_dir)
    return rows


def save_run(folder: Path, name: str, result: Result) -> str:
    """Write a run's time series as ``<name>.csv`` in the study folder; returns the file name."""
    write_columns(folder / f"{name}.csv", result.columns())
    return f"{name}.csv"


def plot_rut_profile(axis, result: Result, title: str) -> None:
    """Ground, virgin snow surface and the front wheel's compacted rut along x, in cm, as the report draws them."""
    front = result.front
    axis.plot(front["x_m"], front["ground_m"] * 100, "k", label="ground")
    axis.plot(front["x_m"], result.scenario.snow_top_m(front["x_m"]) * 100, ":", label="virgin snow")
    axis.plot(front["x_m"], front["surface_m"] * 100, label="rut (compacted snow)")
    axis.set(ylabel="Height (cm)", title=title)
    axis.legend()


def save_figure(figure, path: Path) -> None:
    """Save a matplotlib figure as PNG, whole or not at all, and close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110, bbox_inches="tight")
    plt.close(figure)


def experiment_main(module, description: str) -> None:
    """Command line of an experiment script: ``--out DIR`` and ``--quick``."""
    import argparse

    parser = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    parser.add_argument("--quick", action="store_true", help="shorter runs and fewer cases, for CI")
    args = parser.parse_args()
    from snowcontact.cli import reporting
    from snowcontact.output import check_output_folder

    def experiment() -> None:
        out = check_output_folder("out", args.out)
        for row in run_experiment(module, out, args.quick):
            report = "" if row.measure.report_value is None else f" (report {row.measure.report_value:g})"
            print(f"{row.measure.study} {row.measure.quantity}: {row.value:.4g} {row.measure.unit}{report}")
        print(f"outputs in {out / module.STUDY_DIR}")

    sys.exit(reporting(experiment, {"out", "quick"}))
