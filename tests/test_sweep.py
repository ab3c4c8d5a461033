"""Sweeps: grid parsing, identical rows for any parallelism, resume after SIGKILL; speed limits."""

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest

from snowcontact import ParameterError, RunSpec
from snowcontact.cli import main
from snowcontact.planner import speed_limit
from snowcontact.ride import RunTally, crossing_metrics
from snowcontact.sweep import build_grid, parse_numbers, row_of, run_sweep
from snowcontact.tire import VehicleSetup

REPORT = VehicleSetup.as_in_report()
"""The report's tyre and drive: these tests check the report's model in MuJoCo."""

BASE = RunSpec(run_up_m=0.5, run_out_m=1.0)


def test_ranges_include_both_ends_and_lists_mix():
    assert parse_numbers("speed_kmh", "4:32:4") == [4, 8, 12, 16, 20, 24, 28, 32]
    assert parse_numbers("snow_depth_m", "0,0.145,0.305") == [0, 0.145, 0.305]
    assert parse_numbers("snow_depth_m", "0:0.3:0.1,0.5") == [0, 0.1, 0.2, 0.3, 0.5]
    for bad in ("a,b", "1:2", "5:1:1", "0:1:0"):
        with pytest.raises(ParameterError):
            parse_numbers("speed_kmh", bad)


def test_grid_is_validated_before_any_work():
    with pytest.raises(ParameterError, match="snow_density_gcc"):
        build_grid(BASE, {"snow_depth_m": [0.1], "snow_density_gcc": [1.5]})
    with pytest.raises(ParameterError, match="obstacle"):
        build_grid(BASE, {"obstacle": ["bump9"]})
    with pytest.raises(ParameterError, match="dt_s"):
        build_grid(BASE, {"dt_s": [1e-4, 2e-4]})


def _grid():
    return build_grid(BASE, {"obstacle": ["bump2", "0.05:0.4"], "speed_kmh": [6.0, 12.0], "snow_depth_m": [0.0, 0.145]})


def test_a_rows_settings_are_the_specs_fields_as_asdict_gives_them():
    """Rows and journal names take the settings without ``asdict``'s deep copy: the same dict, the same order."""
    from dataclasses import asdict

    from snowcontact.sweep import settings_of

    for spec in [*_grid(), replace(BASE, terrain_file="x.csv", obstacle=None), replace(BASE, chirp=True)]:
        assert list(settings_of(spec).items()) == list(asdict(spec).items())


def test_one_two_workers_and_dask_give_the_same_rows(tmp_path):
    from distributed import LocalCluster

    cases = _grid()
    serial = run_sweep(cases, tmp_path / "serial.csv", workers=1)
    parallel = run_sweep(cases, tmp_path / "parallel.csv", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask_rows = run_sweep(cases, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert serial == parallel == dask_rows
    assert [row["speed_kmh"] for row in serial[:4]] == [6.0, 6.0, 12.0, 12.0]
    text = (tmp_path / "serial.csv").read_bytes()
    assert text == (tmp_path / "parallel.csv").read_bytes() == (tmp_path / "dask.csv").read_bytes()
    assert not (tmp_path / "serial.csv.parts").exists()
    # One scenario rerun directly gives the same numbers.
    direct = crossing_metrics(cases[3].simulate())
    assert serial[3]["peak_shock_accel_mps2"] == pytest.approx(direct.peak_shock_accel_mps2, rel=1e-12)


SWEEP_ARGS = [
    "sweep", "--obstacle", "bump1,bump3", "--speed-kmh", "4:16:2", "--snow-depth-m", "0,0.145",
    "--run-up-m", "0.5", "--run-out-m", "1",
]  # fmt: skip


HANG_S = 120
"""Bound on what should take a second or two (a sweep stopping, its workers exiting): a hang, not a speed
limit, so generous enough for a loaded 2-core machine."""


def _wait_for_parts(process, journal, count, deadline_s=10 * HANG_S):
    """Until the sweep ``process`` has journalled ``count`` scenarios (its first start compiles the native
    kernels, minutes on a loaded machine); fails, rather than going on with an idle sweep, if it ends first
    or past the deadline."""
    deadline = time.time() + deadline_s
    while len(list(journal.glob("*.json"))) < count:
        assert process.poll() is None, f"the sweep ended (status {process.returncode}) before {count} scenarios"
        assert time.time() < deadline, f"fewer than {count} scenarios journalled in {deadline_s} s"
        time.sleep(0.05)


def _sweep_command(out, workers):
    return [sys.executable, "-m", "snowcontact.cli", *SWEEP_ARGS, "--out", str(out), "--workers", str(workers)]


def test_sweep_killed_mid_run_resumes_to_exactly_the_uninterrupted_rows(tmp_path):
    reference = tmp_path / "reference.csv"
    subprocess.run(_sweep_command(reference, 2), check=True, capture_output=True)
    out = tmp_path / "killed.csv"
    process = subprocess.Popen(
        _sweep_command(out, 1), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    journal = tmp_path / "killed.csv.parts"
    _wait_for_parts(process, journal, 5)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = len(list(journal.glob("*.json")))
    assert 5 <= done < 28, "the sweep should have been killed part-way"
    assert not out.exists()
    subprocess.run(_sweep_command(out, 2), check=True, capture_output=True)
    assert out.read_bytes() == reference.read_bytes()


def test_speed_limit_is_monotone_in_the_limit_and_matches_direct_runs():
    spec = replace(BASE, speed_kmh=8.0)
    limits = [speed_limit(spec, accel_limit_g=g, max_speed_kmh=30.0) for g in (1.2, 1.4, 1.6)]
    speeds = [limit.speed_limit_kmh for limit in limits]
    assert speeds == sorted(speeds)
    for g, limit in zip((1.2, 1.4, 1.6), limits, strict=True):
        at_limit = crossing_metrics(replace(spec, speed_kmh=limit.speed_limit_kmh).simulate())
        assert at_limit.peak_shock_g < g
        if limit.limited_by == "shock":
            over = crossing_metrics(replace(spec, speed_kmh=limit.speed_limit_kmh + 0.1).simulate())
            assert over.peak_shock_g >= g


COMMON = ["--run-up-m", "1", "--run-out-m", "1.5", "--snow-depth-m", "0.145", "--snow-memory", "plastic"]


@pytest.mark.parametrize("model", ["quarter", "half-mujoco"])
def test_a_sweep_row_equals_the_run_of_the_same_case(tmp_path, capsys, model):
    """The sweep and ``run`` share one option table: same defaults, same scenario, same metrics."""
    out = tmp_path / "sweep.csv"
    argv = ["--model", model, "--obstacle", "bump1", *COMMON]
    assert main(["sweep", *argv, "--speed-kmh", "6,9", "--out", str(out), "--workers", "1"]) == 0
    import csv

    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 and rows[1]["run_up_m"] == "1.0" and rows[1]["snow_memory"] == "plastic"
    run_csv = tmp_path / "run.csv"
    assert main(["run", *argv, "--speed-kmh", "9", "--out", str(run_csv)]) == 0
    summary = capsys.readouterr().out
    spec = RunSpec(model=model, obstacle="bump1", speed_kmh=9.0, run_up_m=1.0, run_out_m=1.5, snow_depth_m=0.145,
                   snow_memory="plastic")  # fmt: skip
    metrics = crossing_metrics(spec.simulate()).as_dict()
    assert metrics["absorbed_power_w"] is None and rows[1]["absorbed_power_w"] == ""  # a crossing: rated by shock
    for name, value in metrics.items():
        if isinstance(value, bool):
            assert rows[1][name] == str(value), name
        elif value is not None:
            assert float(rows[1][name]) == pytest.approx(value, rel=1e-12, abs=1e-12), name
    assert f"NRMM shock (30 Hz low-pass) {metrics['peak_shock_accel_mps2'] / 9.80665:.3f} g" in summary
    # The run's CSV is the same simulation: its peak force matches the row's force variation's top.
    import numpy as np

    table = np.genfromtxt(run_csv, delimiter=",", names=True)
    force = table["normal_force_n"] if model == "quarter" else table["front_normal_force_n"]
    assert float(np.ptp(force)) == pytest.approx(float(rows[1]["normal_force_variation_n"]), rel=1e-10)


def test_half_mujoco_sweep_on_worker_processes_and_dask_equals_the_one_process_sweep(tmp_path):
    """The native contact in forked and Dask worker processes (it once read past mjData and crashed workers), each
    with its own compiled models: the same table, byte for byte."""
    from distributed import LocalCluster

    base = replace(BASE, model="half-mujoco", snow_depth_m=0.145, snow_memory="plastic")
    specs = build_grid(base, {"obstacle": ["bump1", "bump3"], "speed_kmh": [8.0, 12.0]})
    local = run_sweep(specs, tmp_path / "local.csv", workers=1)
    forked = run_sweep(specs, tmp_path / "forked.csv", workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(specs, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert remote == local == forked
    table = (tmp_path / "local.csv").read_bytes()
    assert table == (tmp_path / "dask.csv").read_bytes() == (tmp_path / "forked.csv").read_bytes()


CACHED_MODEL_CASES = [
    replace(
        BASE, model="half-mujoco", snow_depth_m=0.145, snow_memory=memory, obstacle="bump1", speed_kmh=12.0, **report
    )
    for memory in ("elastic", "plastic")
    for report in ({"tire_model": "point", "contact_force": "vertical", "drive": "constant-speed"}, {})
] + [replace(BASE, model="quarter-mujoco", ground_contact="native", obstacle="bump3")]
"""The report's setup on elastic and plastic snow, the default radial tyre and torque drive, and native
contact."""


def test_a_run_on_a_cached_model_equals_a_run_on_a_freshly_compiled_one():
    """Sweeps reuse each process's compiled models: no result may move by a bit, and a caller that changes its
    model's options changes no later run."""
    import mujoco

    from snowcontact.multibody import scenes

    for spec in CACHED_MODEL_CASES:
        scenes._compiled_model.cache_clear()
        fresh = spec.simulate()
        cached = spec.simulate()
        assert scenes._compiled_model.cache_info()[:2] == (1, 1), "compiled once, then from the cache"
        assert fresh.columns().keys() == cached.columns().keys()
        for name, values in fresh.columns().items():
            np.testing.assert_array_equal(cached.columns()[name], values, err_msg=f"{spec.label}: {name}")
        assert row_of(spec, RunTally.of(fresh)) == row_of(spec, RunTally.of(cached))
    scenario = CACHED_MODEL_CASES[0].scenario()
    changed = scenes.build_model(scenario, "half-mujoco", "wong", REPORT)
    changed.opt.timestep *= 2
    changed.opt.disableflags = 0
    again = scenes.build_model(scenario, "half-mujoco", "wong", REPORT)
    assert again.opt.timestep == scenario.dt_s and again.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


@pytest.mark.parametrize(
    "spec", CACHED_MODEL_CASES, ids=lambda spec: f"{spec.model}-{spec.snow_memory}-{spec.tire_model or 'default'}"
)
def test_run_steps_are_the_prepared_runs_steps(spec):
    from snowcontact import resolve_run
    from snowcontact.multibody.prepare import prepare_run, run_steps

    scenario = spec.scenario()
    run = resolve_run(scenario, spec.model, spec.ground_contact, spec.setup)
    assert run_steps(run) == prepare_run(run).steps > 0


def _children(pid: int) -> set[int]:
    found = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    fields = handle.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start_sweep(out, workers, interrupts_ignored: bool = False):
    """The sweep in a process of its own; ``interrupts_ignored``: started with SIGINT ignored, as a script's
    background job is (the sweep stops on it all the same)."""

    def ignore_interrupts() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    return subprocess.Popen(
        _sweep_command(out, workers),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=ignore_interrupts if interrupts_ignored else None,
    )


def test_sigint_stops_a_two_worker_sweep_at_once_and_the_rerun_completes(tmp_path):
    reference = tmp_path / "reference.csv"
    subprocess.run(_sweep_command(reference, 2), check=True, capture_output=True)
    out = tmp_path / "stopped.csv"
    process = _start_sweep(out, 2, interrupts_ignored=True)
    _wait_for_parts(process, tmp_path / "stopped.csv.parts", 3)
    workers = _children(process.pid)
    assert workers, "the sweep should be running on worker processes"
    process.send_signal(signal.SIGINT)
    process.send_signal(signal.SIGINT)  # a second interrupt never hangs the clean-up
    _, stderr = process.communicate(timeout=HANG_S)
    assert process.returncode == 130
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1].startswith("snowcontact: stopped: ")
    assert "run the same command to resume" in stderr
    assert not any(_alive(pid) for pid in workers)
    subprocess.run(_sweep_command(out, 2), check=True, capture_output=True)
    assert out.read_bytes() == reference.read_bytes()


def test_sigterm_stops_a_sweep_like_sigint(tmp_path):
    out = tmp_path / "terminated.csv"
    process = _start_sweep(out, 2)
    _wait_for_parts(process, tmp_path / "terminated.csv.parts", 2)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=HANG_S)
    assert process.returncode == 130 and "stopped: " in stderr and "Traceback" not in stderr


def test_sigkill_of_the_sweep_leaves_no_worker_alive(tmp_path):
    out = tmp_path / "killed.csv"
    process = _start_sweep(out, 2)
    _wait_for_parts(process, tmp_path / "killed.csv.parts", 2)
    workers = _children(process.pid)
    assert workers
    process.kill()
    process.wait()
    deadline = time.time() + HANG_S
    while time.time() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


def test_a_damaged_journal_entry_is_found_recomputed_and_reported(tmp_path, capsys):
    out = tmp_path / "damaged.csv"
    argv = [*SWEEP_ARGS[1:], "--out", str(out), "--workers", "1"]
    reference = tmp_path / "reference.csv"
    assert main(["sweep", *SWEEP_ARGS[1:], "--out", str(reference), "--workers", "1"]) == 0
    journal = tmp_path / "damaged.csv.parts"
    journal.mkdir()
    # A resumed sweep whose journal holds one whole entry and one cut short (a failing disk, say).
    specs = _sweep_specs()
    from snowcontact.sweep import _write_part, part_paths, run_case

    good, bad, copied = part_paths(journal, specs)[:3]
    _write_part(good, run_case(specs[0]))
    _write_part(bad, run_case(specs[1]))
    bad.write_text(bad.read_text()[:40])
    # Another scenario's entry under this one's name: its key and its settings are another's.
    _write_part(copied, run_case(specs[0]))
    assert main(["sweep", *argv]) == 0
    assert "2 damaged journal entries" in capsys.readouterr().err
    assert out.read_bytes() == reference.read_bytes()


def test_a_journal_entry_holding_a_nan_is_damaged_and_recomputed(tmp_path):
    """No finished scenario writes NaN or infinity (``write_rows`` refuses them): an entry holding one was edited
    or decayed, and is recomputed as a damaged one is, not written into the table."""
    import json

    from snowcontact.sweep import _journal_rows, _write_part, part_paths, run_case

    specs = _sweep_specs()
    parts = part_paths(tmp_path, specs)
    for index in (0, 1):
        _write_part(parts[index], run_case(specs[index]))
    entry = json.loads(parts[1].read_text())
    entry["row"]["normal_force_variation_n"] = float("nan")
    parts[1].write_text(json.dumps(entry))
    rows, damaged = _journal_rows(parts, specs)
    assert list(rows) == [0] and damaged == 1 and not parts[1].exists()


def test_a_copied_entry_with_its_key_rewritten_is_still_found_by_its_settings(tmp_path):
    from snowcontact.sweep import _journal_rows, _write_part, part_paths, run_case

    specs = _sweep_specs()
    parts = part_paths(tmp_path, specs)
    _write_part(parts[1], run_case(specs[0]))  # the key is right (written under parts[1]), the row is not
    assert _journal_rows(parts, specs) == ({}, 1)
    assert not parts[1].exists()


def test_a_second_sweep_on_the_same_output_is_refused_while_the_first_runs(tmp_path):
    from snowcontact.output import output_lock

    out = tmp_path / "shared.csv"
    with output_lock("out", out):
        lock = tmp_path / "shared.csv.lock"
        assert lock.read_text() == str(os.getpid())
        second = subprocess.run(_sweep_command(out, 1), capture_output=True, text=True, timeout=HANG_S)
        assert second.returncode == 2 and "Traceback" not in second.stderr
        (line,) = second.stderr.strip().splitlines()
        assert f"--out = '{out}'" in line and f"process {os.getpid()} holds {lock}" in line
        assert not out.exists() and not (tmp_path / "shared.csv.parts").exists()
    assert not lock.exists()
    assert subprocess.run(_sweep_command(out, 1), capture_output=True, timeout=HANG_S).returncode == 0
    assert out.exists() and not lock.exists()


def _sweep_specs():
    from snowcontact.cli import _grid, build_parser

    parser, _ = build_parser()
    return _grid(parser.parse_args([*SWEEP_ARGS, "--out", "x.csv"]))


def test_a_worker_killed_by_the_system_is_reported_with_its_scenarios(tmp_path):
    out = tmp_path / "oom.csv"
    command = _sweep_command(out, 2)
    command[command.index("4:16:2")] = "4:16:0.25"  # enough chunks that the victim is busy with one
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_parts(process, tmp_path / "oom.csv.parts", 2)
    victim = min(_children(process.pid))
    os.kill(victim, signal.SIGKILL)  # as the kernel's out-of-memory killer would
    _, stderr = process.communicate(timeout=HANG_S)
    assert process.returncode == 1 and "Traceback" not in stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith("snowcontact: error: ") and f"worker process {victim} died with exit code -9" in line
    # Killed in the middle of a chunk, the line names its scenarios; on a loaded machine the kill may fall
    # between two chunks, where the worker runs none.
    if "scenarios " in line:
        assert line.startswith("snowcontact: error: scenarios ") and "quarter hmmwv over bump" in line
    assert not out.exists()


def test_interrupting_a_large_sweep_never_hangs(tmp_path):
    """Thousands of chunks waiting in the task queue must not block the exit."""
    out = tmp_path / "large.csv"
    command = [*_sweep_command(out, 2)]
    command[command.index("4:16:2")] = "1:40:0.02"
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_parts(process, tmp_path / "large.csv.parts", 1)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=HANG_S)
    assert process.returncode == 130 and "stopped: " in stderr


def test_a_failed_compiled_contact_set_up_leaves_later_runs_intact():
    import mujoco

    from snowcontact import obstacle_scenario, resolve_run, simulate, vehicle
    from snowcontact.multibody.plugin import bound_contacts, load_plugin
    from snowcontact.multibody.prepare import prepare_run

    scenario = obstacle_scenario(vehicle("hmmwv"), "bump2", run_up_m=0.5, run_out_m=0.5)
    before = simulate(scenario, "quarter-mujoco", setup=REPORT).front["normal_force_n"]
    run = prepare_run(resolve_run(scenario, "quarter-mujoco", setup=REPORT))
    load_plugin()
    free = mujoco.MjModel.from_xml_string(
        "<mujoco><extension><plugin plugin='snowcontact.wong'><instance name='track'/></plugin></extension>"
        "<worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>"
    )
    run.contact.wheel_body_ids[:] = 1  # a wheel on a free joint: the plugin refuses it
    with pytest.raises(ValueError, match="slide and hinge"), bound_contacts(run.contacts, free, mujoco.MjData(free)):
        pass
    assert mujoco.get_mjcb_passive() is None
    after = simulate(scenario, "quarter-mujoco", setup=REPORT).front["normal_force_n"]
    np.testing.assert_array_equal(after, before)


def test_a_dask_cluster_that_loses_all_its_workers_is_reported_and_the_rerun_resumes(tmp_path, monkeypatch):
    """All workers gone (here retired; killed or out of memory alike): the sweep stops within its limit,
    naming the scheduler and what is kept, and exits 1; started again on workers that came back, it resumes
    from the journal to the rows of an uninterrupted sweep."""
    import threading

    from distributed import LocalCluster

    from snowcontact import sweep

    monkeypatch.setattr(sweep, "DASK_NO_WORKERS_S", 2.0)
    specs = _sweep_specs()
    out = tmp_path / "lost.csv"
    journal = tmp_path / "lost.csv.parts"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:

        def retire_after_the_first_entries() -> None:
            deadline = time.monotonic() + HANG_S
            while time.monotonic() < deadline and len(list(journal.glob("*.json"))) < 2:
                time.sleep(0.05)
            cluster.scale(0)

        retiring = threading.Thread(target=retire_after_the_first_entries)
        retiring.start()
        start = time.monotonic()
        with pytest.raises(sweep.SweepWorkerFailed, match="has had no workers for 2 s") as error:
            sweep.run_sweep(specs, out, scheduler=cluster.scheduler_address)
        retiring.join()
        assert time.monotonic() - start < HANG_S
        message = str(error.value)
        assert cluster.scheduler_address in message and str(journal) in message and "run the same command" in message
        kept = len(list(journal.glob("*.json")))
        assert 2 <= kept < len(specs) and f"{kept} of {len(specs)} scenarios are kept" in message
        cluster.scale(1)
        cluster.wait_for_workers(1, timeout=HANG_S)  # the sweep's 2 s without workers starts at once
        rows = sweep.run_sweep(specs, out, scheduler=cluster.scheduler_address)
    assert rows == sweep.run_sweep(specs, tmp_path / "reference.csv", workers=1)


def test_sigterm_stops_a_two_worker_mobility_search_at_once_and_its_workers_with_it():
    """``mobility --workers 2`` stopped by a plain ``kill``: exit 130 at once (not after the running depth
    searches), and its workers, which ignore interrupts, go with it."""
    argv = [sys.executable, "-m", "snowcontact.cli", "mobility", "--vehicles", "hmmwv,lgp", "--densities-gcc"]
    argv += ["0.1,0.2", "--workers", "2", "--quiet"]
    process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + HANG_S
    while time.monotonic() < deadline and len(_children(process.pid)) < 2:
        time.sleep(0.1)
    workers = _children(process.pid)
    assert len(workers) >= 2, "the search should be running on worker processes"
    time.sleep(1.0)  # into their first depth searches
    process.send_signal(signal.SIGTERM)
    stopping = time.monotonic()
    _, stderr = process.communicate(timeout=HANG_S)
    assert process.returncode == 130 and stderr.strip().splitlines()[-1] == "snowcontact: stopped"
    assert time.monotonic() - stopping < 10.0
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


CLEAN_UP_INTERRUPTED = """
import signal, sys, time
import multiprocessing
from snowcontact import sweep

multiprocessing.set_start_method("fork", force=True)
sweep._run_chunk = lambda item: time.sleep(60)  # busy workers: the chunks queued stay in the tasks' pipe
sweep._warm_up = lambda specs: None
calls = []
def terminate(self):  # the second interrupt (timeout(1) signals the process and its group) lands in the clean-up
    if not calls:
        calls.append(1)
        raise KeyboardInterrupt
    return multiprocessing.Process.kill(self)
multiprocessing.Process.terminate = terminate
def interrupt(signum, frame):
    raise KeyboardInterrupt
signal.signal(signal.SIGALRM, interrupt)
signal.alarm(2)
work = [([index], ["x" * 4000] * 8) for index in range(100)]  # 3 MB of chunks: more than a pipe holds
try:
    sweep._run_processes(work, 2, lambda index, row: None)
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""


def test_a_sweep_whose_clean_up_is_interrupted_still_exits():
    """The tasks' feeder thread, blocked on a full pipe once the workers stop, is never waited for at exit: a
    second interrupt during the clean-up left the sweep hung there (2 runs in 20 under timeout -s INT)."""
    completed = subprocess.run([sys.executable, "-c", CLEAN_UP_INTERRUPTED], capture_output=True, text=True, timeout=30)
    assert completed.stdout.strip() == "interrupted", completed.stderr
