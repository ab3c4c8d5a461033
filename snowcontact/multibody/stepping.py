"""The step loops of a MuJoCo run: blocks of rows, the ruts committed and the wheels driven step by step.

Per step: the contact's outputs at the state (after ``mj_kinematics``; native contact needs ``mj_forward``),
the rut commit over the step just completed, the speed controller's next command (``drive.pi_step``), then
``mj_step``, whose sensors are those of the state it starts from. ``_python_steps`` is the reference; with the
compiled backend (``_plugin_steps``) the snow contact plugin does the contact's part inside ``mj_step`` (its
``advance``: outputs, rut presses, controller) and the loop keeps rows. The Python backend's contact is each track's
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
from snowcontact.multibody.plugin import (
    MAX_WHEELS,
    OUTPUT_NAMES,
    STATE_COMMAND,
    STATE_INTEGRAL,
    STATE_OUTPUT,
    STATE_PREVIOUS_X,
    BoundContact,
    bound_contacts,
)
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
    gives that row's sensors. The compiled backend leaves the contact's part to the snow contact plugin
    (``_plugin_steps``); ``_python_steps`` is its reference.

    Yields (rows, where a stuck vehicle stopped or None) per block of at most ``block_steps`` steps.
    """
    mj_model, data, contacts = run.mj_model, run.data, run.contacts
    controller = _speed_controller(run) if contacts[0].setup.drive == "torque" else None
    with contextlib.ExitStack() as stack:
        if ground_contact == "wong" and backend == "compiled":
            tracks = stack.enter_context(bound_contacts(contacts, mj_model, data, controller=controller))
            blocks = _plugin_steps(run, tracks, controller, progress, block_steps)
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


def _plugin_steps(run: PreparedRun, tracks: list[BoundContact], controller, progress, block_steps: int):
    """``_python_steps`` with the snow contact plugin: per step one ``mj_step``, whose ``advance`` records the
    outputs at the state it reaches, presses the ruts over the step and runs the speed controller.

    The loop here only keeps rows (the outputs as the plugin state holds them, sorted per block) and decides
    when a run ends and when the track window moves. The reference
    moves the window before the outputs at the state after the move point; here they were taken before, in
    the old window: the same values, as every sample is a function of its x and the old window still holds
    the wheels' reach there.
    """
    mj_model, data, contacts, steps = run.mj_model, run.data, run.contacts, run.steps
    travel = mj_model.joint("travel").dofadr[0]
    last_step = int(steps * STUCK_TIME_FACTOR) if controller is not None else steps
    rows = _empty_rows(mj_model, _wheel_count(run), block_steps)
    # The first row's outputs at the start, with the driver's first command; then its first update, as in the
    # reference's first pass, which the plugin's advance does from then on.
    mujoco.mj_forward(mj_model, data)
    for track in tracks:
        track.start(data)
    if controller is not None:
        _drive_first_step(tracks, controller, float(data.qvel[travel]), mj_model.opt.timestep)
    # Where each recorded output of each wheel, track by track, lies in the plugin state.
    names = ["fx_n" if name == "longitudinal_force_n" else name for name in OUTPUTS]
    wheel_columns = [
        mj_model.plugin_stateadr[track.instance] + STATE_OUTPUT + wheel
        for track in tracks
        for wheel in range(track.wheels)
    ]
    columns = np.array([[MAX_WHEELS * OUTPUT_NAMES.index(name) + column for column in wheel_columns] for name in names])
    plugin_rows = np.empty((block_steps, data.plugin_state.size))
    front = mj_model.plugin_stateadr[tracks[0].instance] + STATE_PREVIOUS_X  # the front wheel's x
    previous_front_x = None
    move_at_m = contacts[0].window.move_at_m
    count = 0

    def filled(count: int):
        rows["outputs"][:count] = plugin_rows[:count][:, columns]
        return rows, count

    for step in range(last_step + 1):
        moving = previous_front_x is not None and previous_front_x > move_at_m
        if moving:
            previous = plugin_rows[count - 1].copy()
        if count == block_steps or (moving and count):
            yield *filled(count), False, False
            count = 0
        if moving:
            for contact, track in zip(contacts, tracks, strict=True):
                first = mj_model.plugin_stateadr[track.instance] + STATE_PREVIOUS_X
                contact.follow(float(np.min(previous[first : first + track.wheels])))
                track.refresh()
            move_at_m = contacts[0].window.move_at_m
        if progress is not None and step % BLOCK_STEPS == 0:
            progress(min(step, steps), steps)
        rows["time"][count] = data.time
        rows["qpos"][count] = data.qpos
        rows["qvel"][count] = data.qvel
        plugin_rows[count] = data.plugin_state
        count += 1
        previous_front_x = float(data.plugin_state[front])
        if controller is None:
            if step == steps:
                yield *filled(count), True, False
                return
        else:
            if previous_front_x >= run.end_m:
                yield *filled(count), True, False
                return
            speed = float(data.qvel[travel])
            if speed <= 0.0 or step == last_step:
                yield *filled(count), True, True
                return
        mujoco.mj_step(mj_model, data)
        _check_warnings(data, step)
        rows["sensors"][count - 1] = data.sensordata


def _drive_first_step(tracks: list[BoundContact], controller: SpeedController, speed: float, dt_s: float) -> None:
    """The driver's update at the start (``_python_steps``' first pass): the plugin's state takes its command and
    integral, and its ``advance`` drives from there."""
    traction = OUTPUT_NAMES.index("traction_n")
    commands = [track.state[STATE_COMMAND : STATE_COMMAND + track.wheels] for track in tracks]
    saturated = any(
        np.any(np.abs(track.outputs[traction]) < np.abs(command) - 1e-9)
        for track, command in zip(tracks, commands, strict=True)
    )
    command = controller.command_n(speed, dt_s, bool(saturated))
    for track in tracks:
        track.state[STATE_COMMAND : STATE_COMMAND + track.wheels] = command[: track.wheels]
    tracks[0].state[STATE_INTEGRAL] = controller.integral_m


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
