"""Every experiment runs in quick mode; the summary is what the CSV outputs say."""

import csv
import re

import numpy as np
import pytest

from snowcontact import studies
from snowcontact.cli import main

EXPERIMENTS = studies.experiment_paths()


def test_there_is_a_script_per_study():
    names = {path.stem.split("_")[0] for path in EXPERIMENTS}
    assert names == {"s1", "s2", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s12", "s13"}
    for path in EXPERIMENTS:
        module = studies.load_experiment(path)
        assert module.__doc__ and "?" in module.__doc__.splitlines()[0], f"{path.name} must say its question"


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out), "--quick"]) == 0
    return out


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.stem)
def test_each_experiment_writes_figures_recording_and_rows(reproduced, path):
    folder = reproduced / studies.load_experiment(path).STUDY_DIR
    pngs, recordings = list(folder.glob("*.png")), list(folder.glob("*.rrd"))
    assert pngs and recordings
    assert all(p.stat().st_size > 5_000 for p in pngs + recordings)
    with open(folder / "rows.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert rows and all(np.isfinite(float(row["value"])) for row in rows)


def test_summary_equals_values_recomputed_from_the_csv_outputs(reproduced):
    with open(reproduced / "summary.csv") as handle:
        summary = list(csv.DictReader(handle))
    recomputed = 0
    for path in EXPERIMENTS:
        module = studies.load_experiment(path)
        folder = reproduced / module.STUDY_DIR
        with open(folder / "rows.csv") as handle:
            rows = {row["quantity"]: row for row in csv.DictReader(handle)}
        for row in (r for r in summary if r["study"] == module.STUDY):
            assert rows[row["quantity"]]["value"] == row["value"]
            recomputed += 1
    assert recomputed == len(summary) > 30
    # Recompute a few by hand from the raw CSV columns, without studies.evaluate.
    s1 = reproduced / "s1_convergence"
    rigid = np.loadtxt(s1 / "rigid.csv", delimiter=",", skiprows=1, usecols=4)
    snow = np.loadtxt(s1 / "snow.csv", delimiter=",", skiprows=1, usecols=4)
    value = {r["quantity"]: float(r["value"]) for r in summary if r["study"] == "S1"}
    assert value["normal force variation, rigid"] == pytest.approx(np.ptp(rigid), rel=1e-5)
    nrmse = 100 * np.sqrt(np.mean((snow - rigid) ** 2)) / np.ptp(rigid)
    assert value["normal force NRMSE, snow vs rigid"] == pytest.approx(nrmse, rel=1e-5)
    bumps = reproduced / "s2_s4_bumps"
    bare = np.loadtxt(bumps / "bump1_bare.csv", delimiter=",", skiprows=1, usecols=4)
    covered = np.loadtxt(bumps / "bump1_snow.csv", delimiter=",", skiprows=1, usecols=4)
    reduction = next(r for r in summary if r["quantity"] == "bump1 normal force variation reduction by snow")
    assert float(reduction["value"]) == pytest.approx(100 * (1 - np.ptp(covered) / np.ptp(bare)), rel=1e-5)
    assert float(reduction["report_value"]) == 45.0
    assert float(reduction["difference"]) == pytest.approx(float(reduction["value"]) - 45.0, abs=1e-3)


def test_summary_markdown_has_a_section_per_study_in_order_with_its_assumptions_once(reproduced):
    text = (reproduced / "summary.md").read_text()
    assert text.count(".png") >= 7 and text.count(".rrd") >= 7
    headings = re.findall(r"^## (S\S+)$", text, flags=re.MULTILINE)
    assert headings == sorted(headings, key=lambda name: int(name[1:].split("-")[0])) and "S6" in headings
    assert headings.index("S2-S4") < headings.index("S10")
    rows = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| quantity")]
    s10 = text.split("## S10")[1].split("## S11")[0]
    assert s10.count("Assumptions:") == 1 and "snow cases: 14.5 cm" in s10
    assert all(len(row) < 300 for row in rows)  # no assumption string repeated on every row
    assert "lowest speed | km/h |" in s10  # in the README's unit


def test_welch_psd_of_a_sine_peaks_at_its_frequency():
    time_s = np.arange(0, 20, 1e-3)
    frequency, psd = studies.welch_psd(time_s, np.sin(2 * np.pi * 7.0 * time_s), resolution_hz=0.25)
    assert frequency[np.argmax(psd)] == pytest.approx(7.0, abs=0.25)
    # Parseval: the PSD integrates to the signal's variance.
    assert np.trapezoid(psd, frequency) == pytest.approx(0.5, rel=0.02)


def test_an_experiment_script_refuses_a_bad_folder_in_one_line_and_a_stopped_one_leaves_no_part(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    script = next(path for path in EXPERIMENTS if path.stem == "s2_s4_bumps")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    refused = subprocess.run([sys.executable, str(script), "--out", str(a_file)], capture_output=True, text=True)
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1, refused.stderr
    assert refused.stderr.startswith("snowcontact: error: --out = ") and "a directory" in refused.stderr
    out = tmp_path / "out"
    running = subprocess.Popen([sys.executable, str(script), "--out", str(out), "--quick"], stderr=subprocess.PIPE)
    time.sleep(4.0)  # past the imports, into the runs and their files
    running.send_signal(signal.SIGTERM)
    _, stderr = running.communicate(timeout=60)
    assert running.returncode in (0, 130), stderr  # 0: it had finished
    assert not list(out.rglob("*.part")) and b"Traceback" not in stderr
