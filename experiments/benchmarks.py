"""How fast is snowcontact where it counts, measured side by side with a baseline?

Four benchmarks, each timing the fast route and its baseline in the same run
(the machine is shared and noisy: compare ratios, not seconds):

1. the exact sinkage solve against the report's table method (candidate
   sinkages 0.25 mm apart, interpolated residual) on many states: speed ratio
   and both methods' largest error;
2. the half-car on plastic snow, MuJoCo steps per second with the compiled
   snow callback against the same model with contact off and no callback
   (target >= 0.7), and the Python callback for reference; and a native
   mujoco.rollout of many starts on 1 and 2 threads (the callback takes no GIL);
3. the batched analytic quarter-car: scenario-steps per second against one
   scenario at a time;
4. a half-car sweep: scenarios per minute per core, and the speed-up from 1 to
   2 worker processes (target: 10,000 scenarios in 5 minutes on 2 cores);
5. accuracy per cost: the analytic quarter-car's peak normal force at several
   steps against a reference at an eighth of the default step, on bumps 1-3
   under 14.5 cm of snow and on the chirp (the default step's error is what
   chose it);
6. with ``--sweep-10000`` only (tens of minutes): the real sweep of 10,086
   half-car crossings on 2 workers, in the report's setup and in the default one,
   each against its physical limit measured in the same run (``bench_sweep_10000``).

Run: ``snowcontact bench [--quick] [--sweep-10000] [--json FILE]`` or ``python experiments/benchmarks.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import brentq

from snowcontact import (
    RunSpec,
    RunTally,
    SnowCover,
    VehicleSetup,
    chirp_scenario,
    obstacle_scenario,
    resolve_run,
    simulate,
    vehicle,
)
from snowcontact.multibody import mjcf
from snowcontact.multibody.contact import LINEAR_STAGES, passive_callback
from snowcontact.multibody.plugin import STATE_BASE_SPAN, STATE_BASE_USES, bound_contacts
from snowcontact.multibody.prepare import prepare_run, run_steps
from snowcontact.multibody.scenes import configured_scene
from snowcontact.quarter_car import simulate_quarter_car_batch
from snowcontact.runs import lane_field
from snowcontact.scenario import DEFAULT_DT_S
from snowcontact.snow import WongSnowLaw
from snowcontact.sweep import _write_part, build_grid, parse_numbers, row_of, run_sweep

TABLE_STEP_M = 0.25e-3
"""The report's candidate-sinkage spacing (section 3)."""


def _best_of(function, repeats: int) -> float:
    """Shortest wall time of several calls, s (the least disturbed by other load)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def report_table_sinkage(law: WongSnowLaw, overlap_m: np.ndarray, chunk: int = 20_000) -> np.ndarray:
    """The report's method: eq. 9 residual on candidates 0.25 mm apart, zero crossing interpolated."""
    # Candidates from 0 to z_w inclusive; at z_w the snow pressure is infinite, so a root in
    # the last interval resolves to its lower end (the table cannot do better than its step).
    candidates = np.append(np.arange(0.0, law.max_sinkage_m, TABLE_STEP_M), law.max_sinkage_m)
    stiffness = law.tire_stiffness_n_per_m / law.contact_area_m2
    with np.errstate(divide="ignore"):
        snow = -law.strength_pa * np.log1p(-candidates / law.max_sinkage_m)
    result = np.empty_like(overlap_m)
    for start in range(0, overlap_m.size, chunk):
        overlap = overlap_m[start : start + chunk, None]
        residual = snow[None, :] - stiffness * (overlap - candidates[None, :])
        above = np.argmax(residual >= 0.0, axis=1)
        above = np.where(np.any(residual >= 0.0, axis=1), above, candidates.size - 1)
        below = np.maximum(above - 1, 0)
        rows = np.arange(overlap.shape[0])
        r0, r1 = residual[rows, below], residual[rows, above]
        with np.errstate(invalid="ignore"):
            fraction = np.where(np.isfinite(r1) & (r1 != r0), -r0 / np.where(r1 != r0, r1 - r0, 1.0), 0.0)
        result[start : start + chunk] = candidates[below] + fraction * (candidates[above] - candidates[below])
    return result


def bench_sinkage(states: int) -> dict:
    law = WongSnowLaw.for_corner(SnowCover(0.145, 0.25), vehicle("hmmwv"))
    rng = np.random.default_rng(0)
    # Overlaps covering unloaded to three times the static load.
    overlap = rng.uniform(0.0, 3.0 * float(law.overlap_at_pressure_m(55e3)), states)
    exact_s = _best_of(lambda: law.sinkage_m(overlap), 3)
    table_s = _best_of(lambda: report_table_sinkage(law, overlap), 1)
    exact, table = law.sinkage_m(overlap), report_table_sinkage(law, overlap)
    reference = []
    for value in overlap[:200]:

        def eq10(d, value=value):
            return np.exp(-law.kappa_per_m * (value - d)) + d / law.max_sinkage_m - 1

        reference.append(brentq(eq10, 0.0, min(value, law.max_sinkage_m), xtol=1e-16, rtol=1e-15) if value > 0 else 0.0)
    reference = np.array(reference)
    return {
        "states": states,
        "exact_s": exact_s,
        "table_s": table_s,
        "speed_ratio": table_s / exact_s,
        "exact_max_error_m": float(np.max(np.abs(exact[:200] - reference))),
        "table_max_error_m": float(np.max(np.abs(table - exact))),
        "target_speed_ratio": 20.0,
    }


def _half_car_on_snow():
    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=1.0, run_out_m=2.0)
    run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", VehicleSetup.as_in_report()))
    return run.mj_model, run.data, run.contact


def bench_callback(steps: int) -> dict:
    model, data, contact = _half_car_on_snow()
    start_state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, start_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def run():
        mujoco.mj_setState(model, data, start_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    with bound_contacts([contact], model, data, commits=False):  # the forces alone, as the Python callback
        compiled_s = _best_of(run, 5)
    with passive_callback(contact.callback):
        python_s = _best_of(run, 1)
    off_s = _best_of(run, 5)  # contact is disabled in wong models; no callback now
    return {
        "steps": steps,
        "steps_per_s_no_contact": steps / off_s,
        "steps_per_s_compiled": steps / compiled_s,
        "steps_per_s_python": steps / python_s,
        "compiled_over_no_contact": off_s / compiled_s,
        "python_over_no_contact": off_s / python_s,
        "target_compiled_over_no_contact": 0.7,
    }


def _plugin_rollout_s(scenario, setup: VehicleSetup, steps: int) -> float:
    """Wall time of ``steps`` steps of the bound half-car in ``mujoco.rollout`` alone, s: the plugin as any MuJoCo
    program runs it (advance presses the ruts and drives), without snowcontact's step loop around it."""
    from mujoco import rollout

    from snowcontact.multibody.stepping import _speed_controller, _start_bound

    run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", setup))
    if math.isfinite(run.contacts[0].window.move_at_m):  # rollout alone never moves the window
        raise ValueError("the run outgrows its track window: time it with the step loop only")
    mj_model, data = run.mj_model, run.data
    controller = _speed_controller(run) if setup.drive == "torque" else None
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    with bound_contacts(run.contacts, mj_model, data, controller=controller) as tracks:
        _start_bound(mj_model, data, tracks, controller)
        start = np.empty(mujoco.mj_stateSize(mj_model, spec))
        mujoco.mj_getState(mj_model, data, start, spec)
        began = time.perf_counter()
        rollout.rollout(mj_model, data, start[None], nstep=steps)
        return time.perf_counter() - began


def bench_plastic_run(run_out_m: float) -> dict:
    """Half-car runs on plastic snow (each step commits the rut), compiled, with the report's setup, the
    default (radial tyre, torque drive) and the default with the linear ray law: the step loop's rate
    (``steps_per_s_*``), that of the plugin in ``mujoco.rollout`` alone (``rollout_steps_per_s_*``: the same
    steps without snowcontact's loop, as any MuJoCo program runs the scene) and that of the whole ``simulate``
    (model building, statics and result assembly too), each against bare native MuJoCo steps of the setup's own
    model with contact off (``no_contact_steps_per_s_*``: ``mujoco.rollout``, the plugin unbound; the default's
    model, with its spinning wheels and drive, costs MuJoCo 4-11 % more a step than the report's), timed after
    each run of a setup too and taken at their best, so that a busy spell meets both sides."""
    from mujoco import rollout

    from snowcontact.multibody.stepping import _step_blocks

    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=1.0, run_out_m=run_out_m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    figures = {}
    setups = (
        ("report_setup", VehicleSetup.as_in_report()),
        ("default_setup", VehicleSetup()),
        ("linear_rays", VehicleSetup(ray_law="linear")),
    )
    for name, setup in setups:
        bare = prepare_run(resolve_run(scenario, "half-mujoco", "wong", setup))
        initial = np.empty(mujoco.mj_stateSize(bare.mj_model, spec))
        mujoco.mj_getState(bare.mj_model, bare.data, initial, spec)

        def bare_s(bare=bare, initial=initial) -> float:
            return _best_of(lambda: rollout.rollout(bare.mj_model, bare.data, initial[None], nstep=bare.steps), 3)

        off_s = [bare_s()]  # measured beside the setup's runs: the machine's load meets both alike
        simulate(scenario, "half-mujoco", setup=setup)  # warm the caches
        loop_s, whole_s, alone_s = [], [], []
        for _ in range(3):
            run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", setup))
            start = time.perf_counter()
            steps = sum(rows["time"].size for rows, _ in _step_blocks(run, "wong", "compiled")) - 1
            loop_s.append(time.perf_counter() - start)
            alone_s.append(_plugin_rollout_s(scenario, setup, steps))
            start = time.perf_counter()
            simulate(scenario, "half-mujoco", setup=setup)
            whole_s.append(time.perf_counter() - start)
            off_s.append(bare_s())
        no_contact = bare.steps / min(off_s)
        figures[f"steps_{name}"] = steps
        figures[f"no_contact_steps_per_s_{name}"] = no_contact
        figures[f"steps_per_s_{name}"] = steps / min(loop_s)
        figures[f"rollout_steps_per_s_{name}"] = steps / min(alone_s)
        figures[f"whole_run_steps_per_s_{name}"] = steps / min(whole_s)
        figures[f"{name}_over_no_contact"] = figures[f"steps_per_s_{name}"] / no_contact
        figures[f"rollout_{name}_over_no_contact"] = figures[f"rollout_steps_per_s_{name}"] / no_contact
        figures[f"whole_run_{name}_over_no_contact"] = figures[f"whole_run_steps_per_s_{name}"] / no_contact
    return {
        **figures,
        "target_report_setup_over_no_contact": 0.9,
        "target_default_setup_over_no_contact": 0.5,
    }


def _contact_seconds_per_step(scenario, model: str, setup: VehicleSetup, states: int) -> float:
    """The compiled contact's own cost per step, s: ``mj_forward`` with every track's plugin instance bound
    less without, at ``states`` states taken evenly from a compiled run of the scenario, each timed over many
    repeats (with the point tyre the contact is a few microseconds of a step), times the full evaluations a
    step makes: the point tyre's at RK4's four stages and at the step's end, the radial tyre's at the step's
    end only (its stages move that evaluation by its Jacobian, about a hundredth of its cost; counted at every
    step end, although a base spanning two steps leaves 37-43 % of them without it)."""
    from snowcontact.multibody.stepping import _step_blocks

    blocks = list(_step_blocks(prepare_run(resolve_run(scenario, model, "wong", setup)), "wong", "compiled"))
    qpos = np.concatenate([rows["qpos"] for rows, _ in blocks])
    qvel = np.concatenate([rows["qvel"] for rows, _ in blocks])
    picked = np.linspace(0, len(qpos) - 1, states).astype(int)
    repeats = 200
    fresh = prepare_run(resolve_run(scenario, model, "wong", setup))
    mj_model, data = fresh.mj_model, fresh.data

    def forwards(bound=()) -> float:
        seconds = 0.0
        for i in picked:
            data.qpos[:], data.qvel[:] = qpos[i], qvel[i]
            for track in bound:  # no step began here: every evaluation is in full
                track.state[STATE_BASE_USES] = LINEAR_STAGES
                track.state[STATE_BASE_SPAN] = 1
            start = time.perf_counter()
            for _ in range(repeats):
                mujoco.mj_forward(mj_model, data)
            seconds += time.perf_counter() - start
        return seconds

    best_bound, best_free = float("inf"), float("inf")
    for _ in range(3):  # interleaved: the machine's load meets both alike
        with bound_contacts(fresh.contacts, mj_model, data, commits=False) as bound:
            best_bound = min(best_bound, forwards(bound))
        best_free = min(best_free, forwards())
    evaluations = 1 if setup.tire_model == "radial" else 5
    return evaluations * max(best_bound - best_free, 0.0) / (repeats * states)


def bench_full_car(run_out_m: float) -> dict:
    """Cost per step of the full car (four wheels on two tracks, cab on its mounts) against the half-car, both
    compiled on plastic snow over bump 1, with the report's setup and the default: the whole step loop (the full
    car also on a 2-D ``SnowField`` over the lane, pressed step by step), and the contact's own cost per step
    (its law timed alone at states along the run), against the bare native MuJoCo step of the same models with
    contact off (``mujoco.rollout``)."""
    from mujoco import rollout

    from snowcontact.multibody.stepping import _step_blocks

    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=1.0, run_out_m=run_out_m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    figures, bare_s = {}, {}
    for model in ("half-mujoco", "full-mujoco"):
        run = prepare_run(resolve_run(scenario, model, "wong", VehicleSetup.as_in_report()))
        initial = np.empty(mujoco.mj_stateSize(run.mj_model, spec))
        mujoco.mj_getState(run.mj_model, run.data, initial, spec)
        seconds = _best_of(
            lambda run=run, x=initial: rollout.rollout(run.mj_model, run.data, x[None], nstep=run.steps), 3
        )
        bare_s[model] = seconds / run.steps
    setups = (
        ("report_setup", VehicleSetup.as_in_report()),
        ("default_setup", VehicleSetup()),
        ("linear_rays", VehicleSetup(ray_law="linear")),
    )
    for name, setup in setups:
        step_s, contact_s = {}, {}
        for model, on_field in (("half-mujoco", False), ("full-mujoco", False), ("full-mujoco", True)):
            simulate(scenario, model, setup=setup)  # warm the caches
            seconds, steps = [], 0
            for _ in range(3):
                field = lane_field(scenario, model) if on_field else None
                run = prepare_run(resolve_run(scenario, model, "wong", setup, field=field))
                start = time.perf_counter()
                steps = sum(rows["time"].size for rows, _ in _step_blocks(run, "wong", "compiled"))
                seconds.append(time.perf_counter() - start)
            step_s[model, on_field] = min(seconds) / steps
            if not on_field:
                contact_s[model] = _contact_seconds_per_step(scenario, model, setup, states=50)
        half, full, full_field = step_s["half-mujoco", False], step_s["full-mujoco", False], step_s["full-mujoco", True]
        figures[f"steps_per_s_half_{name}"] = 1.0 / half
        figures[f"steps_per_s_full_{name}"] = 1.0 / full
        figures[f"full_over_half_cost_per_step_{name}"] = full / half
        figures[f"full_on_snow_field_over_half_cost_per_step_{name}"] = full_field / half
        figures[f"contact_us_per_step_half_{name}"] = 1e6 * contact_s["half-mujoco"]
        figures[f"contact_us_per_step_full_{name}"] = 1e6 * contact_s["full-mujoco"]
        figures[f"full_over_half_contact_cost_{name}"] = contact_s["full-mujoco"] / contact_s["half-mujoco"]
    return {
        "bare_full_over_half_cost_per_step": bare_s["full-mujoco"] / bare_s["half-mujoco"],
        **figures,
        "target_full_over_half_contact_cost": 1.5,
    }


def bench_rollout_threads(states: int) -> dict:
    """Native rollout of many starts with the compiled contact, on 1 and on 2 threads."""
    from mujoco import rollout

    model, data, contact = _half_car_on_snow()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    starts = np.tile(initial, (states, 1))
    steps = 2_000
    timings = {}
    for threads in (1, 2):
        datas = [mujoco.MjData(model) for _ in range(threads)]
        with contextlib.ExitStack() as stack:  # the threads share the rut, which they only read
            for data in datas:
                stack.enter_context(bound_contacts([contact], model, data, commits=False))
            timings[threads] = _best_of(lambda datas=datas: rollout.rollout(model, datas, starts, nstep=steps), 3)
    # Plastic snow and the drive: a scene whose plugin instance binds itself and keeps its ruts in the
    # plugin state, so that each thread's data presses its own (the default setup on the quarter-car).
    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=0.5, run_out_m=0.5)
    vehicle_xml, scene, meshes = configured_scene(resolve_run(scenario, "quarter-mujoco", "wong", VehicleSetup()))
    configured = mjcf.compile_scene(vehicle_xml, scene, meshes)
    start_data = mujoco.MjData(configured)
    mujoco.mj_resetDataKeyframe(configured, start_data, configured.key("start").id)
    initial = np.empty(mujoco.mj_stateSize(configured, spec))
    mujoco.mj_getState(configured, start_data, initial, spec)
    plastic_starts, plastic_steps = np.tile(initial, (4, 1)), 300  # the states hold the ruts: keep them few
    plastic = {}
    for threads in (1, 2):
        datas = [mujoco.MjData(configured) for _ in range(threads)]
        plastic[threads] = _best_of(
            lambda datas=datas: rollout.rollout(configured, datas, plastic_starts, nstep=plastic_steps), 3
        )
    return {
        "rollouts": states,
        "steps_each": steps,
        "steps_per_s_1_thread": states * steps / timings[1],
        "steps_per_s_2_threads": states * steps / timings[2],
        "speedup_1_to_2_threads": timings[1] / timings[2],
        "plastic_drive_speedup_1_to_2_threads": plastic[1] / plastic[2],
        "target_plastic_drive_speedup": 1.8,
    }


def bench_batch(scenarios: int) -> dict:
    speeds = np.linspace(4.0, 20.0, scenarios)
    batch = [
        obstacle_scenario(vehicle("hmmwv"), "bump1", float(v), 1.0, 2.0, snow=SnowCover(0.145, 0.25, memory="elastic"))
        for v in speeds
    ]
    step_count = sum(s.step_count for s in batch)
    batch_s = _best_of(lambda: simulate_quarter_car_batch(batch), 1)
    sample = batch[: max(2, scenarios // 20)]
    single_s = _best_of(lambda: [simulate(s) for s in sample], 1)
    single_rate = sum(s.step_count for s in sample) / single_s
    return {
        "scenarios": scenarios,
        "batch_scenario_steps_per_s": step_count / batch_s,
        "single_scenario_steps_per_s": single_rate,
        "speed_ratio": step_count / batch_s / single_rate,
    }


def bench_sweep(scenarios: int) -> dict:
    speeds = list(np.linspace(4.0, 24.0, max(scenarios // 4, 1)))
    # The report's setup (point tyre, vertical force, constant speed): one native rollout per scenario, the
    # figure the 10,000-crossing target was set on. Driven runs step in Python between native callbacks.
    base = RunSpec(
        model="half-mujoco",
        run_up_m=1.0,
        run_out_m=2.0,
        snow_memory="elastic",
        tire_model="point",
        contact_force="vertical",
        drive="constant-speed",
    )
    cases = build_grid(base, {"obstacle": ["bump1", "bump3"], "speed_kmh": speeds, "snow_depth_m": [0.0, 0.145]})
    timings = {}
    with tempfile.TemporaryDirectory() as folder:
        for workers in (1, 2):
            start = time.perf_counter()
            run_sweep(cases, Path(folder) / f"w{workers}.csv", workers=workers)
            timings[workers] = time.perf_counter() - start
    per_minute_per_core = len(cases) / timings[1] * 60
    return {
        "scenarios": len(cases),
        "seconds_1_worker": timings[1],
        "seconds_2_workers": timings[2],
        "scenarios_per_minute_per_core": per_minute_per_core,
        "speedup_1_to_2_workers": timings[1] / timings[2],
        "projected_minutes_for_10000_on_2_workers": 10_000 / (len(cases) / timings[2]) / 60,
        "target_minutes_for_10000_on_2_cores": 5.0,
    }


ROUTE_RUN = """
import resource, sys, time
from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.cli import main
crossing = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=SnowCover(0.1, memory="plastic"))
simulate(crossing, "half-mujoco", setup=VehicleSetup.as_in_report())  # warm the caches before the clock starts
start = time.perf_counter()
main(sys.argv[1:])
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, time.perf_counter() - start)
"""
"""A route run in a fresh process that prints its peak resident memory (MB) and its run time (s), compiling first."""


def bench_route_memory(lengths_km: tuple[float, float]) -> dict:
    """Peak memory and time of a plastic half-car route (ISO 8608 class C, 30 km/h, 14.5 cm of snow, the
    report's setup, written to CSV every 10th row) at two lengths, each in its own process: held in a moving
    track window and streamed, the longer route should need about the shorter's memory and time in proportion."""
    import subprocess
    import sys

    figures = {}
    with tempfile.TemporaryDirectory() as folder:
        for length_km in lengths_km:
            command = [sys.executable, "-c", ROUTE_RUN, "run", "--model", "half-mujoco", "--iso-road", "C"]
            command += ["--road-length-m", f"{length_km * 1000:g}", "--speed-kmh", "30", "--snow-depth-m", "0.145"]
            command += ["--snow-memory", "plastic", "--tire-model", "point", "--contact-force", "vertical"]
            command += ["--drive", "constant-speed", "--decimate", "10", "--quiet", "--out", f"{folder}/route.csv"]
            output = subprocess.run(command, capture_output=True, text=True, check=True).stdout
            peak_mb, seconds = (float(value) for value in output.split("\n")[-2].split())
            figures[length_km] = peak_mb, seconds
    (short_km, (short_mb, short_s)), (long_km, (long_mb, long_s)) = figures.items()
    label = "{:g}km".format
    return {
        f"peak_mb_{label(short_km)}": short_mb,
        f"peak_mb_{label(long_km)}": long_mb,
        "peak_ratio": long_mb / short_mb,
        "target_peak_ratio": 1.2,
        f"seconds_per_km_{label(short_km)}": short_s / short_km,
        f"seconds_per_km_{label(long_km)}": long_s / long_km,
        "time_per_km_ratio": (long_s / long_km) / (short_s / short_km),
    }


SWEEP_10000_VALUES = {
    "obstacle": ["bump1", "bump2", "bump3"],
    "speed_kmh": parse_numbers("speed_kmh", "4:24:0.5"),
    "snow_depth_m": parse_numbers("snow_depth_m", "0:0.4:0.01"),
}
"""3 bumps x 41 speeds x 41 depths (bare ground first), on elastic and on plastic snow: 10,086 crossings, the
first full grid of round steps at 10,000 or more."""
SWEEP_10000_RUN_UP_M = 0.5
"""The shortest run-up a bump crossing accepts (the envelope profile must start flat: the tyre radius, 0.47 m).
The run starts at its static equilibrium at speed, so nothing needs to settle: the peaks of a 5 m run-up are the
same to 1e-4 (``tests/test_bench.py``)."""
SWEEP_10000_RUN_OUT_M = 0.5
"""After the rear wheel leaves the bump (the front wheel runs a wheelbase further): the peaks are over by then,
the same to 1e-4 as with 5 m (the mean motion resistance, a mean over the run, depends on its length)."""
SWEEP_10000_WORKERS = 2
SWEEP_10000_HELP = (
    "also run the real 10,000-crossing half-car sweep on 2 workers first, in the report's setup and in the default "
    "one (tens of minutes)"
)
SWEEP_10000_TARGET_MINUTES = {"report": 5.0, "default": 10.0}
"""The issue's targets for the sweep in the report's setup and in the default one (radial tyre, torque drive)."""
SWEEP_10000_TARGET_OVER_LIMIT = 1.5
"""How close to its physical limit the report-setup sweep should come."""
SWEEP_10000_SETUPS = {
    "report": {"tire_model": "point", "contact_force": "vertical", "drive": "constant-speed"},
    "default": {},
}
"""The setups the sweep runs in: the report's (the one the 10,000-crossing target was first set on) and the
defaults (``VehicleSetup()``: radial tyre, torque drive)."""
BREAKDOWN_SAMPLE = 40
"""Crossings spread over the grid that are timed phase by phase, one at a time, after the sweep."""


def sweep_10000_grid(setup: str = "report") -> list[RunSpec]:
    """The 10,086 half-car crossings in one of ``SWEEP_10000_SETUPS``, as ``snowcontact sweep`` builds them."""
    base = RunSpec(
        model="half-mujoco",
        run_up_m=SWEEP_10000_RUN_UP_M,
        run_out_m=SWEEP_10000_RUN_OUT_M,
        **SWEEP_10000_SETUPS[setup],
    )
    # snow_memory takes one value per sweep: the two memories are two grids in one run_sweep.
    return [
        spec
        for memory in ("elastic", "plastic")
        for spec in build_grid(replace(base, snow_memory=memory), SWEEP_10000_VALUES)
    ]


def _bare_step_s(spec: RunSpec, steps: int = 2_000, repeats: int = 5) -> float:
    """Time of one native ``mj_step`` of this run's model with contact off and no callback (``mujoco.rollout``,
    no Python between steps), s (best of several)."""
    from mujoco import rollout

    run = prepare_run(spec.resolve())
    spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(run.mj_model, spec_state))
    mujoco.mj_getState(run.mj_model, run.data, initial, spec_state)
    return _best_of(lambda: rollout.rollout(run.mj_model, run.data, initial[None], nstep=steps), repeats) / steps


def _phase_times_ms(specs: list[RunSpec], folder: Path) -> dict[str, list[float]]:
    """Each crossing's phases as a sweep worker runs them, ms: set-up (scenario, model copy, data, sampled track,
    static equilibrium), the run (stepping, outputs, result), metrics and validity, its journal file."""
    phases = {"setup": [], "run_elastic": [], "run_plastic": [], "metrics": [], "journal": []}
    importlib.import_module("scipy.signal")  # a worker imports it once for thousands of crossings, not per sample
    for index, spec in enumerate(specs):
        start = time.perf_counter()
        prepare_run(spec.resolve())
        setup_s = time.perf_counter() - start
        start = time.perf_counter()
        result = spec.simulate()
        run_s = time.perf_counter() - start - setup_s  # simulate prepares the same run again
        start = time.perf_counter()
        row = row_of(spec, RunTally.of(result))
        metrics_s = time.perf_counter() - start
        start = time.perf_counter()
        _write_part(folder / f"{index}.json", row)
        journal_s = time.perf_counter() - start
        phases["setup"].append(setup_s * 1e3)
        phases[f"run_{spec.snow_memory}"].append(run_s * 1e3)
        phases["metrics"].append(metrics_s * 1e3)
        phases["journal"].append(journal_s * 1e3)
    return phases


def bench_sweep_10000(every: int = 1, setup: str = "report") -> dict:
    """The real sweep: ``sweep_10000_grid(setup)`` (every ``every``-th crossing of it) on 2 workers into a
    temporary folder, as ``snowcontact sweep`` runs it, against its physical limit measured in the same run.

    The limit is the steps the crossings need (``run_steps``) times the time of a bare ``mj_step`` of the
    half-car (contact off, no callback) on this machine, over 2 workers; ``over_limit`` is the measured time
    over it. The sweep runs first, from this process as it is (``bench --sweep-10000`` runs it before the other
    benchmarks, so its workers compile what a user's sweep compiles). Then a sample of the crossings is timed
    phase by phase (means per crossing, ms); ``overhead_ms`` is what the sweep took per crossing and worker
    beyond those phases: process start, compilation, queues, load from elsewhere on the machine.
    """
    start = time.perf_counter()
    specs = sweep_10000_grid(setup)[::every]
    described = {
        "report": "the report's setup (point tyre, vertical force, constant speed)",
        "default": "the default setup (radial tyre, torque drive)",
    }
    print(
        f"sweep_10000 ({setup}): {len(specs)} half-car crossings (bumps 1-3, 4-24 km/h, 0-0.4 m of snow, elastic "
        f"and plastic) in {described[setup]}, run-up {SWEEP_10000_RUN_UP_M:g} m, run-out {SWEEP_10000_RUN_OUT_M:g} m, "
        f"on {SWEEP_10000_WORKERS} workers...",
        flush=True,
    )
    with tempfile.TemporaryDirectory() as folder:
        run_sweep(specs, Path(folder) / "sweep.csv", workers=SWEEP_10000_WORKERS)
        seconds = time.perf_counter() - start
        steps = sum(run_steps(spec.resolve()) for spec in specs)
        step_s = _bare_step_s(specs[len(specs) // 2])
        sample = [specs[i] for i in np.linspace(0, len(specs) - 1, min(BREAKDOWN_SAMPLE, len(specs))).astype(int)]
        phases = _phase_times_ms(sample, Path(folder))
    limit_minutes = steps * step_s / SWEEP_10000_WORKERS / 60
    means = {f"{name}_ms": float(np.mean(values)) if values else 0.0 for name, values in phases.items()}
    phases_ms = means["setup_ms"] + means["metrics_ms"] + means["journal_ms"]
    phases_ms += float(np.mean(phases["run_elastic"] + phases["run_plastic"]))
    return {
        "scenarios": len(specs),
        "workers": SWEEP_10000_WORKERS,
        "run_up_m": SWEEP_10000_RUN_UP_M,
        "run_out_m": SWEEP_10000_RUN_OUT_M,
        "minutes": seconds / 60,
        "scenarios_per_s": len(specs) / seconds,
        "steps": steps,
        "bare_step_us": step_s * 1e6,
        "limit_minutes": limit_minutes,
        "over_limit": seconds / 60 / limit_minutes,
        "target_minutes": SWEEP_10000_TARGET_MINUTES[setup],
        **({"target_over_limit": SWEEP_10000_TARGET_OVER_LIMIT} if setup == "report" else {}),
        "breakdown_sample": len(sample),
        **means,
        "bare_physics_ms": steps / len(specs) * step_s * 1e3,
        "overhead_ms": seconds * SWEEP_10000_WORKERS / len(specs) * 1e3 - phases_ms,
    }


DT_STEPS_S = (2e-3, 1e-3, 5e-4, 2.5e-4)
DT_REFERENCE_S = DEFAULT_DT_S / 8


def bench_dt_accuracy(chirp_duration_s: float) -> dict:
    """Peak normal force error of each step against the reference, %, and the steps per second of each."""
    cases = {
        bump: lambda dt, bump=bump: obstacle_scenario(
            vehicle("hmmwv"), bump, snow=SnowCover(0.145, 0.25), run_up_m=1.0, run_out_m=2.0, dt_s=dt
        )
        for bump in ("bump1", "bump2", "bump3")
    }
    cases["chirp"] = lambda dt: chirp_scenario(vehicle("hmmwv"), duration_s=chirp_duration_s, dt_s=dt)
    results = {}
    for name, make in cases.items():
        reference = float(np.max(simulate(make(DT_REFERENCE_S)).front["normal_force_n"]))
        for dt in DT_STEPS_S:
            peak = float(np.max(simulate(make(dt)).front["normal_force_n"]))
            results[f"{name}_dt_{dt:g}_peak_error_percent"] = 100 * abs(peak - reference) / reference
    results["reference_dt_s"] = DT_REFERENCE_S
    return results


BARE_STEPS_CODE = """
import sys, mujoco
from snowcontact.multibody import mjcf
from snowcontact.models import MODELS
from snowcontact.vehicles import vehicle
corner = vehicle("hmmwv")
xml = MODELS["half-mujoco"].vehicle_xml(corner, "-339000 -4000", driven=True, cab_mounts=True)
model = mjcf.compile_scene(xml, mjcf.scene_xml("vehicle.xml"))
model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
data = mujoco.MjData(model)
for _ in range(int(sys.argv[1])):
    mujoco.mj_step(model, data)
"""
"""A process that builds the half-car's scene and takes bare MuJoCo steps (contact off): what a fresh
``snowcontact run`` costs at least."""


def bench_fresh_process(repeats: int) -> dict:
    """What a user feels first, each in a new process, best of ``repeats``, interleaved: ``import snowcontact``,
    the first run (``snowcontact run --model half-mujoco --obstacle bump1 --snow-depth-m 0.145``, the default
    radial tyre and torque drive; and with the point tyre), and a bare MuJoCo process that builds the same
    scene and takes as many steps with contact off."""
    import subprocess
    import sys

    cli = [sys.executable, "-m", "snowcontact.cli", "run", "--model", "half-mujoco", "--obstacle", "bump1"]
    cli += ["--snow-depth-m", "0.145"]
    steps = round(
        simulate(obstacle_scenario(vehicle("hmmwv"), "bump1", snow=SnowCover(0.145)), "half-mujoco").time_s.size
    )
    commands = {
        "import": [sys.executable, "-c", "import snowcontact"],
        "first_run": cli,
        "first_run_point_tyre": [*cli, "--tire-model", "point"],
        "bare_mujoco_process": [sys.executable, "-c", BARE_STEPS_CODE, str(steps)],
    }
    best = dict.fromkeys(commands, math.inf)
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            for name, command in commands.items():
                start = time.perf_counter()
                subprocess.run(command, cwd=folder, check=True, capture_output=True)
                best[name] = min(best[name], time.perf_counter() - start)
    return {
        "steps": steps,
        **{f"{name}.seconds": seconds for name, seconds in best.items()},
        "first_run_over_bare_mujoco_process": best["first_run"] / best["bare_mujoco_process"],
        "target_first_run_seconds": 3.0,
        "target_import_seconds": 1.0,
    }


BENCHMARKS = {
    "fresh_process": (bench_fresh_process, 1, 3),
    "sinkage_solve": (bench_sinkage, 100_000, 1_000_000),
    "snow_callback": (bench_callback, 2_000, 20_000),
    "plastic_callback": (bench_plastic_run, 0.5, 5.0),
    "full_car": (bench_full_car, 0.5, 5.0),
    "rollout_threads": (bench_rollout_threads, 8, 32),
    "batched_quarter_car": (bench_batch, 200, 1_000),
    "half_car_sweep": (bench_sweep, 40, 200),
    "dt_accuracy": (bench_dt_accuracy, 2.0, 60.0),
    "route_memory": (bench_route_memory, (0.05, 0.25), (2.0, 10.0)),
}
"""name: (function, quick size, full size)."""


def run_all(quick: bool = False, sweep_10000: bool = False, only: list[str] | None = None) -> dict:
    """Every benchmark of ``BENCHMARKS`` (or those named in ``only``); with ``sweep_10000`` the real
    10,000-crossing sweep first (several minutes), so that it starts as a user's sweep does."""
    runs = {
        name: (function, quick_size if quick else full_size)
        for name, (function, quick_size, full_size) in BENCHMARKS.items()
        if only is None or name in only
    }
    if sweep_10000:
        runs = {
            "sweep_10000": (bench_sweep_10000, 1),
            "sweep_10000_default": (lambda every: bench_sweep_10000(every, setup="default"), 1),
            **runs,
        }
    results = {}
    for name, (function, size) in runs.items():
        results[name] = function(size)
        values = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in results[name].items())
        print(f"{name}: {values}", flush=True)
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (about two minutes)")
    parser.add_argument("--only", help="run only these benchmarks, a list a,b,c")
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    parser.add_argument("--sweep-10000", action="store_true", help=SWEEP_10000_HELP)
    args = parser.parse_args(argv)
    only = None if args.only is None else [name.strip() for name in args.only.split(",")]
    unknown = [name for name in only or () if name not in BENCHMARKS]
    if unknown:
        parser.error(f"--only: unknown benchmark {', '.join(unknown)} (one of {', '.join(BENCHMARKS)})")
    results = run_all(args.quick, args.sweep_10000, only)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
