"""The step loops of a MuJoCo run: blocks of rows, the ruts committed and the wheels driven step by step.

Per step: the contact's outputs at the state (after ``mj_kinematics``; native contact needs ``mj_forward``),
the rut commit over the step just completed, the speed controller's next command (``drive.pi_step``), then
``mj_step``, whose sensors are those of the state it starts from. ``_python_steps`` is the reference; the
compiled backend runs the same loop in native code (``native_law.step_kernel``) a block at a time, returning
to Python for progress and Ctrl-C between blocks. The Python backend's contact is each track's
``WongContact.callback``, installed as MuJoCo's passive callback for the run (``passive_callback``).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from snowcontact.drive import SpeedController
from snowcontact.errors import SimulationDiverged
from snowcontact.multibody.contact import passive_callback
from snowcontact.multibody.prepare import PreparedRun, prepare_run
from snowcontact.multibody.results import OUTPUTS, field_frames, frame_level_m, result_block
from snowcontact.quarter_car import PROGRESS_EVERY_STEPS
from snowcontact.result import Result

if TYPE_CHECKING:
    from snowcontact.runs import ResolvedRun


def mujoco_blocks(run: ResolvedRun, progress=None) -> Iterator[Result]:
    """A resolved MuJoCo run (``runs.resolve_run``) as consecutive blocks of at most ``BLOCK_STEPS`` rows, each a
    ``Result`` (the last carries ``stopped_at_m``): a consumer that writes and forgets them holds one block at a
    time. ``progress(steps_done, steps)`` is called between blocks of steps.

    With a ``field`` and ``frame_interval_s``, the blocks are that long (at most ``BLOCK_STEPS``, and cut where
    the track window moves) and each carries the field's surface at its end (``Result.snow_field``; the first
    also the field as the run found it): the ruts as they grow.

    Raises:
        SimulationDiverged: a non-finite state, a MuJoCo warning or a state the physics cannot reach.
    """
    field, frame_interval_s = run.field, run.frame_interval_s
    block_steps = BLOCK_STEPS
    if frame_interval_s is not None:
        block_steps = min(max(round(frame_interval_s / run.scenario.dt_s), 1), BLOCK_STEPS)
    prepared = prepare_run(run)
    frames = None if frame_interval_s is None else ([float(prepared.data.time)], [frame_level_m(field)])
    first_step = 0
    for rows, stopped_at_m in _step_blocks(prepared, run.ground_contact, run.backend, progress, block_steps):
        block = result_block(prepared, run, rows, stopped_at_m, first_step)
        if frames is not None:
            if not frames[0] or rows["time"][-1] > frames[0][-1]:  # a first block of one row is the start's frame
                frames[0].append(float(rows["time"][-1]))
                frames[1].append(frame_level_m(field))
            block = dataclasses.replace(block, snow_field=field_frames(field, *frames) if frames[0] else None)
            frames = ([], [])
        yield block
        first_step += rows["time"].size


def _check_warnings(data: mujoco.MjData, step: int) -> None:
    if not np.any(data.warning.number):  # a view of the counters: the loop below costs 0.2 ms a step
        return
    for index, warning in enumerate(data.warning):
        if warning.number:
            name = mujoco.mjtWarning(index).name
            raise SimulationDiverged(data.time, step, f"MuJoCo warning {name}", warning.lastinfo)


STUCK_TIME_FACTOR = 4.0
"""A driven run that has not reached its end in this many times its time at the set speed is stuck."""
BLOCK_STEPS = PROGRESS_EVERY_STEPS
"""Rows of a block: the step loops return to Python (progress, Ctrl-C, outputs) after this many steps."""


def _empty_rows(mj_model: mujoco.MjModel, wheels: int, steps: int) -> dict[str, np.ndarray]:
    return {
        "time": np.empty(steps),
        "qpos": np.empty((steps, mj_model.nq)),
        "qvel": np.empty((steps, mj_model.nv)),
        "sensors": np.empty((steps, mj_model.nsensordata)),
        "outputs": np.empty((steps, len(OUTPUTS), wheels)),
    }


def _filled(rows: dict[str, np.ndarray], count: int) -> dict:
    """A copy of the first ``count`` rows, the outputs by name (the buffers are refilled for the next block)."""
    filled = {name: rows[name][:count].copy() for name in ("time", "qpos", "qvel", "sensors")}
    filled["outputs"] = {name: rows["outputs"][:count, i].copy() for i, name in enumerate(OUTPUTS)}
    return filled


def _wheel_count(run: PreparedRun) -> int:
    return len(run.wheel_prefixes)


def _speed_controller(run: PreparedRun) -> SpeedController:
    """The driver, holding the speed from the start: its integral carries the force that balances it."""
    mj_model, data, contacts = run.mj_model, run.data, run.contacts
    mujoco.mj_forward(mj_model, data)
    holding_n = -sum(float(np.sum(c.evaluate(*c.wheel_positions(data), c.belly_point(data)).fx_n)) for c in contacts)
    controller = SpeedController.for_vehicle(
        contacts[0].scenario_speed_mps,
        float(mj_model.body_subtreemass[mj_model.body("carriage").id]),
        _wheel_count(run),
        contacts[0].setup.wheel_torque_limit_nm / contacts[0].rolling_radius_m,
        holding_n,
    )
    command = controller.command_n(float(data.qvel[mj_model.joint("travel").dofadr[0]]), 0.0)
    for contact in contacts:
        contact.traction_command_n[:] = command[: len(contact.wheel_body_ids)]
    return controller


def _step_blocks(run: PreparedRun, ground_contact: str, backend: str, progress=None, block_steps: int = BLOCK_STEPS):
    """Step by step, committing the rut after every step and driving the wheels (``drive="torque"``).

    Per step: the contact's outputs at the state (from ``mj_kinematics``; native contact needs
    ``mj_forward``), the rut commit over the step just completed, the driver's next command,
    then ``mj_step``, whose sensor values are those of the state it starts from, with the rut
    and command the step uses. A run ends at a state it does not step from: ``mj_forward``
    gives that row's sensors. The compiled backend runs this loop in native code
    (``native_law.step_kernel``); ``_python_steps`` is its reference.

    Yields (rows, where a stuck vehicle stopped or None) per block of at most ``block_steps`` steps.
    """
    mj_model, data, contacts = run.mj_model, run.data, run.contacts
    controller = _speed_controller(run) if contacts[0].setup.drive == "torque" else None
    with contextlib.ExitStack() as stack:
        if ground_contact == "wong" and backend == "compiled":
            from snowcontact.multibody.native_law import native_callback

            slots = [stack.enter_context(native_callback(c, mj_model, data))[0] for c in contacts]
            blocks = _native_steps(run, slots, controller, progress, block_steps)
        else:
            if ground_contact == "wong":
                stack.enter_context(passive_callback(lambda m, d: [c.callback(m, d) for c in contacts]))
            blocks = _python_steps(run, ground_contact, controller, progress, block_steps)
        for rows, count, finished, stopped in blocks:
            stopped_at_m = None
            if finished:
                mujoco.mj_forward(mj_model, data)  # the last state, not stepped from
                rows["sensors"][count - 1] = data.sensordata
                stopped_at_m = float(contacts[0].wheel_positions(data)[0][0]) if stopped else None
            yield _filled(rows, count), stopped_at_m


def _python_steps(run: PreparedRun, ground_contact: str, controller, progress, block_steps: int):
    """The Python reference of the step loop: yields (rows, count, finished, stopped short of the end)."""
    mj_model, data, contacts, steps = run.mj_model, run.data, run.contacts, run.steps
    travel = mj_model.joint("travel").dofadr[0]
    last_step = int(steps * STUCK_TIME_FACTOR) if controller is not None else steps
    rows = _empty_rows(mj_model, _wheel_count(run), block_steps)
    previous = None  # per track: (x, forces) of the last state
    count = 0
    for step in range(last_step + 1):
        moving = previous is not None and previous[0][0][0] > contacts[0].window.move_at_m
        if count == block_steps or (moving and count):
            yield rows, count, False, False
            count = 0
        if moving:
            for contact, (x, _) in zip(contacts, previous, strict=True):
                contact.follow(float(np.min(x)))
        if progress is not None and step % BLOCK_STEPS == 0:
            progress(min(step, steps), steps)
        if ground_contact == "native":
            mujoco.mj_forward(mj_model, data)
            tracks = [(contact.wheel_positions(data)[0], None) for contact in contacts]
            normal_n = [_native_normal_forces(mj_model, data, contact.wheel_body_ids) for contact in contacts]
            outputs = dict.fromkeys(OUTPUTS, 0.0) | {"normal_force_n": np.concatenate(normal_n)}
        else:
            mujoco.mj_kinematics(mj_model, data)
            tracks = []
            for track, contact in enumerate(contacts):
                x, z = contact.wheel_positions(data)
                forces = contact.evaluate(x, z, contact.belly_point(data))
                if previous is not None:
                    contact.ruts.commit(previous[track][0], x, previous[track][1], forces)
                tracks.append((x, forces))
            outputs = {name: np.concatenate([getattr(f, name) for _, f in tracks]) for name in OUTPUTS}
        previous = tracks
        rows["time"][count], rows["qpos"][count], rows["qvel"][count] = data.time, data.qpos, data.qvel
        for i, name in enumerate(OUTPUTS):
            rows["outputs"][count, i] = outputs[name]
        count += 1
        if controller is None:
            if step == steps:
                yield rows, count, True, False
                return
        else:
            if tracks[0][0][0] >= run.end_m:
                yield rows, count, True, False
                return
            speed = float(data.qvel[travel])
            if speed <= 0.0 or step == last_step:
                yield rows, count, True, True
                return
            commands = np.concatenate([c.traction_command_n for c in contacts])
            saturated = bool(np.any(np.abs(outputs["traction_n"]) < np.abs(commands) - 1e-9))
            command = controller.command_n(speed, mj_model.opt.timestep, saturated)
            for contact in contacts:
                contact.traction_command_n[:] = command[: len(contact.wheel_body_ids)]
        mujoco.mj_step(mj_model, data)
        _check_warnings(data, step)
        rows["sensors"][count - 1] = data.sensordata


def _native_steps(run: PreparedRun, slots, controller, progress, block_steps: int):
    """``_python_steps`` in native code (``native_law.step_kernel``), a block per call."""
    from snowcontact.multibody import native_law

    mj_model, data, contacts, steps = run.mj_model, run.data, run.contacts, run.steps
    ints = np.zeros(6, dtype=np.int64)
    ints[native_law.I_STEPS] = steps
    ints[native_law.I_LAST_STEP] = int(steps * STUCK_TIME_FACTOR) if controller is not None else steps
    ints[native_law.I_TRAVEL_DOF] = mj_model.joint("travel").dofadr[0]
    ints[native_law.I_DRIVEN] = controller is not None
    floats = np.zeros(9)
    floats[native_law.F_TIME], floats[native_law.F_DT] = data.time, mj_model.opt.timestep
    floats[native_law.F_END], floats[native_law.F_MOVE_AT] = run.end_m, contacts[0].window.move_at_m
    if controller is not None:
        floats[native_law.F_TARGET : native_law.F_INTEGRAL + 1] = (
            controller.target_mps,
            controller.proportional_n_per_mps,
            controller.integral_n_per_m,
            controller.wheel_force_limit_n,
            controller.integral_m,
        )
    previous = np.zeros((2, _wheel_count(run)))
    rows = _empty_rows(mj_model, _wheel_count(run), block_steps)
    slot_numbers = np.array([slot.slot for slot in slots], dtype=np.int64)
    kernel = native_law.step_kernel()
    status = native_law.RUNNING
    while status == native_law.RUNNING:
        if progress is not None:
            progress(min(int(ints[native_law.I_STEP]), steps), steps)
        count, status = kernel(
            mj_model._address,
            data._address,
            slot_numbers,
            data.qpos,
            data.qvel,
            data.sensordata,
            data.warning.number,
            ints,
            floats,
            previous,
            *rows.values(),
        )
        if status == native_law.WARNED:
            _check_warnings(data, int(ints[native_law.I_STEP]))
        if status == native_law.MOVE:
            if count:
                yield rows, count, False, False
            first = 0
            for contact, slot in zip(contacts, slots, strict=True):
                wheels = len(contact.wheel_body_ids)
                contact.follow(float(np.min(previous[0, first : first + wheels])))
                slot.refresh(contact)
                first += wheels
            floats[native_law.F_MOVE_AT] = contacts[0].window.move_at_m
            status = native_law.RUNNING
            continue
        yield rows, count, status != native_law.RUNNING, status == native_law.STUCK


def _native_normal_forces(mj_model: mujoco.MjModel, data: mujoco.MjData, wheel_ids: np.ndarray) -> np.ndarray:
    """Each wheel's contact force along the contact normals, N (native contact)."""
    forces = np.zeros(len(wheel_ids))
    wrench = np.zeros(6)
    for index in range(data.ncon):
        geoms = data.contact[index].geom
        bodies = (mj_model.geom_bodyid[geoms[0]], mj_model.geom_bodyid[geoms[1]])
        for wheel, wheel_id in enumerate(wheel_ids):
            if wheel_id in bodies:
                mujoco.mj_contactForce(mj_model, data, index, wrench)
                forces[wheel] += wrench[0]
    return forces
