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
import functools
import math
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
    STATE_DRIVE_AT_LIMIT,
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


def _check_warnings(data: mujoco.MjData, step: int, start_time_s: float, dt_s: float) -> None:
    """Stop at a MuJoCo warning of the step taken from row ``step`` (at ``start_time_s``): its time is the one
    that step reached (MuJoCo has reset an unstable data to its initial state by then)."""
    if not np.any(data.warning.number):  # a view of the counters: the loop below costs 0.2 ms a step
        return
    for index, warning in enumerate(data.warning):
        if warning.number:
            name = mujoco.mjtWarning(index).name
            raise SimulationDiverged(start_time_s + dt_s, step, f"MuJoCo warning {name}", warning.lastinfo)


STUCK_TIME_FACTOR = 4.0
"""A driven run that has not reached its end in this many times its time at the set speed is stuck."""


def drive_at_limit(commands_n: np.ndarray, traction_capped: bool, controller: SpeedController) -> bool:
    """Whether the drive gives all it can at the state a step reached, with the command applied over that step: a
    wheel's traction falls short of its command (the ground's grip), or the command is the driveline's largest. A
    vehicle brought to a stop short of that is not stuck: the driver's integral keeps raising the command (at a
    crawl over a bump's face, say)."""
    return traction_capped or bool(np.any(np.abs(commands_n) >= controller.wheel_force_limit_n))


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
    """Step by step, committing the rut after every step (the radial tyre's at its full evaluations) and driving
    the wheels (``drive="torque"``).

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
    for contact in contacts:  # the run's first evaluation is its first base, as the plugin's start
        contact.stage_base = None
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
            normal_n, vertical_n = zip(
                *(_native_normal_forces(mj_model, data, contact.wheel_body_ids) for contact in contacts), strict=True
            )
            outputs = dict.fromkeys(OUTPUTS, 0.0) | {
                "normal_force_n": np.concatenate(normal_n),
                "vertical_force_n": np.concatenate(vertical_n),
            }
        else:
            mujoco.mj_kinematics(mj_model, data)
            tracks = []
            for track, contact in enumerate(contacts):
                x, z = contact.wheel_positions(data)
                forces, in_full = contact.step_end_forces(x, z, contact.belly_point(data))  # as the plugin's advance
                if previous is not None and in_full:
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
            commands = np.concatenate([c.traction_command_n for c in contacts])
            saturated = bool(np.any(np.abs(outputs["traction_n"]) < np.abs(commands) - 1e-9))
            if (speed <= 0.0 and drive_at_limit(commands, saturated, controller)) or step == last_step:
                yield rows, count, True, True
                return
            command = controller.command_n(speed, mj_model.opt.timestep, saturated)
            for contact in contacts:
                contact.traction_command_n[:] = command[: len(contact.wheel_body_ids)]
        mujoco.mj_step(mj_model, data)
        _check_warnings(data, step, rows["time"][count - 1], mj_model.opt.timestep)
        rows["sensors"][count - 1] = data.sensordata


def _plugin_steps(run: PreparedRun, tracks: list[BoundContact], controller, progress, block_steps: int):
    """``_python_steps`` with the snow contact plugin: the steps taken by ``mujoco.rollout`` in chunks, each
    ``mj_step``'s ``advance`` recording the outputs at the state it reaches, pressing the ruts over the step and
    running the speed controller; the rows are read off the rolled-out states.

    The loop here only keeps rows (the outputs as the plugin state holds them) and decides, row by row as the
    reference does, when a block is full, when the track window moves and when the run ends. A chunk is rolled
    out ahead of those decisions: while the window has yet to move no further than ``CHUNK_TRAVEL_M`` (so that
    the wheels stay inside the window it began in: every sample is a function of its x, so rows taken in the old
    window after the move point are the new window's), then to the block's or the run's end, a driven run
    ``APPROACH_SHARE`` of the way to its end at a time. Where a chunk overran the end of the run or a stuck
    vehicle, the ruts and the state go back to the chunk's start and it is rolled out again to that row; past a
    MuJoCo warning, stepped again one ``mj_step`` at a time: the same rows and ruts as the reference's, bit for
    bit.
    """
    mj_model, data, contacts, steps = run.mj_model, run.data, run.contacts, run.steps
    travel = mj_model.joint("travel").dofadr[0]
    last_step = int(steps * STUCK_TIME_FACTOR) if controller is not None else steps
    rows = _empty_rows(mj_model, _wheel_count(run), block_steps)
    _start_bound(mj_model, data, tracks, controller)
    # Where each recorded output of each wheel, track by track, lies in the plugin state.
    plugin_names = {"longitudinal_force_n": "fx_n", "vertical_force_n": "fz_n"}
    names = [plugin_names.get(name, name) for name in OUTPUTS]
    wheel_columns = [
        mj_model.plugin_stateadr[track.instance] + STATE_OUTPUT + wheel
        for track in tracks
        for wheel in range(track.wheels)
    ]
    columns = np.array([[MAX_WHEELS * OUTPUT_NAMES.index(name) + column for column in wheel_columns] for name in names])
    front = mj_model.plugin_stateadr[tracks[0].instance] + STATE_PREVIOUS_X  # the front wheel's x
    chunk = _Chunks(mj_model, data, contacts)
    front_at = chunk.plugin_at + front
    # Where the drive's limit over each row's step lies: in the first track's state, which holds the integral.
    at_limit_at = chunk.plugin_at + mj_model.plugin_stateadr[tracks[0].instance] + STATE_DRIVE_AT_LIMIT
    output_at = chunk.plugin_at + columns  # each row's outputs, read off its state alone
    last_plugin_state = None  # that of the last row taken
    previous_front_x = None
    move_at_m = contacts[0].window.move_at_m
    count = 0

    def stops(row_states: np.ndarray, first_step: int) -> np.ndarray:
        """Whether the reference ends the run at each of these consecutive rows (it records such a row and steps
        no further), the first of them row ``first_step``."""
        at = first_step + np.arange(row_states.shape[0])
        if controller is None:
            return at == steps
        ended = row_states[:, front_at] >= run.end_m
        stopped = (row_states[:, chunk.qvel_at + travel] <= 0.0) & (row_states[:, at_limit_at] != 0.0)
        return ended | stopped | (at == last_step)

    step = 0
    while True:
        moving = previous_front_x is not None and previous_front_x > move_at_m
        if count == block_steps or (moving and count):
            yield rows, count, False, False
            count = 0
        if moving:
            for contact, track in zip(contacts, tracks, strict=True):
                first = mj_model.plugin_stateadr[track.instance] + STATE_PREVIOUS_X
                contact.follow(float(np.min(last_plugin_state[first : first + track.wheels])))
                track.refresh()
            move_at_m = contacts[0].window.move_at_m
        if progress is not None and step % BLOCK_STEPS == 0:
            progress(min(step, steps), steps)
        if not chunk.rows_left:
            limit = (steps if controller is None else last_step) - step
            if math.isfinite(move_at_m):
                chunk.roll(block_steps - count, limit, stops, step, CHUNK_TRAVEL_M)
            else:  # the window holds the rest of the track: a driven run rolls most of the way to its end at once
                speed_mps, front_x_m = float(data.qvel[travel]), float(data.plugin_state[front])
                ahead = None if controller is None else _approach_steps(run, speed_mps, front_x_m)
                chunk.roll(block_steps - count, limit if ahead is None else min(limit, ahead), stops, step)
        # The rows up to the next one at which the reference acts: a full block, progress, the window's move.
        states, sensors = chunk.take(min(block_steps - count, BLOCK_STEPS - step % BLOCK_STEPS))
        over = np.flatnonzero(states[:, front_at] > move_at_m)
        if over.size and sensors is not None:  # the run's last row moves nothing: no step follows it
            chunk.give_back(states.shape[0] - over[0] - 1)
            states, sensors = states[: over[0] + 1], sensors[: over[0] + 1]
        taken = slice(count, count + states.shape[0])
        rows["time"][taken] = states[:, 0]
        rows["qpos"][taken] = states[:, chunk.qpos_at : chunk.qpos_at + mj_model.nq]
        rows["qvel"][taken] = states[:, chunk.qvel_at : chunk.qvel_at + mj_model.nv]
        rows["outputs"][taken] = states[:, output_at]
        last_plugin_state = states[-1, chunk.plugin_at :].copy()
        count += states.shape[0]
        step += states.shape[0]
        previous_front_x = float(states[-1, front_at])
        if sensors is None:  # the run's last row
            stuck = controller is not None and previous_front_x < run.end_m
            yield rows, count, True, stuck
            return
        rows["sensors"][taken] = sensors


CHUNK_TRAVEL_M = 0.5
"""How far the wheels may travel in one rolled-out chunk of steps while the track window has yet to move, m: less
than its margin (``track.WINDOW_MARGIN_M``) beyond their reach, so that a chunk begun before the window's move
point stays inside the window it began in."""
APPROACH_SHARE = 0.9
"""Of the way left to a driven run's end, the share a chunk rolls out at the speed it starts at once the window
holds the rest of the track: a chunk that overruns the end is rolled out again to it, one that falls short is
followed by another."""


def _approach_steps(run: PreparedRun, speed_mps: float, front_x_m: float) -> int:
    """Steps of ``APPROACH_SHARE`` of the way from the front wheel at ``front_x_m`` to the run's end at
    ``speed_mps`` (at least one)."""
    way_m = APPROACH_SHARE * max(run.end_m - front_x_m, 0.0)
    return max(1, int(way_m / (max(abs(speed_mps), 1e-3) * run.mj_model.opt.timestep)))


class _Chunks:
    """Rows rolled out ahead (``mujoco.rollout``), taken in order: each row's full physics state and the sensors
    of the step taken from it (None for the run's last row, from which no step is taken); ``data`` is at the
    state after the last row rolled out."""

    def __init__(self, mj_model: mujoco.MjModel, data: mujoco.MjData, contacts) -> None:
        self.mj_model, self.data = mj_model, data
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        size = functools.partial(mujoco.mj_stateSize, mj_model)
        self.qpos_at = size(mujoco.mjtState.mjSTATE_TIME)
        self.qvel_at = size(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS)
        self.plugin_at = size(int(self.spec) & ~int(mujoco.mjtState.mjSTATE_PLUGIN))  # the state's last part
        self.states = np.empty((0, size(self.spec)))
        self.sensors: np.ndarray | None = np.empty((0, mj_model.nsensordata))
        self.next = 0
        # What the plugin writes besides the state: each track's rut, the ruts its wheels meet, the field's strips.
        self.ruts = [
            nodes
            for contact in contacts
            if contact.ruts.rut is not None
            for nodes in (contact.ruts.rut, *contact.ruts.met_ruts, *contact.ruts.field_strips)
        ]
        self.contacts = contacts
        self.travel = mj_model.joint("travel").dofadr[0]
        self.target_mps = contacts[0].scenario_speed_mps
        self.driven = contacts[0].setup.drive == "torque"

    @property
    def rows_left(self) -> int:
        return self.states.shape[0] - self.next

    def take(self, most: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The next rows, at most ``most``; the last row alone, with no sensors."""
        if self.sensors is None:
            self.next += 1
            return self.states[self.next - 1 : self.next], None
        end = min(self.next + most, self.states.shape[0])
        taken = slice(self.next, end)
        self.next = end
        return self.states[taken], self.sensors[taken]

    def give_back(self, count: int) -> None:
        self.next -= count

    def _keep(self, states: np.ndarray, sensors: np.ndarray | None) -> None:
        self.states, self.sensors, self.next = states, sensors, 0

    def _rut_snapshot(self, travel_m: float) -> list[tuple[slice, np.ndarray]]:
        """The nodes a chunk may press, each rut's, copied: from the rear wheel's reach behind to the front
        wheel's reach ahead after ``travel_m`` (a tenth of a metre more each way); all of them for an unbounded
        chunk (a vehicle stuck early in one may roll back)."""
        if not math.isfinite(travel_m):
            return [(slice(None), rut.sinkage_nodes_m.copy()) for rut in self.ruts]
        mujoco.mj_kinematics(self.mj_model, self.data)  # the wheels where the data's state has them
        x = [x for contact in self.contacts for x in contact.wheel_positions(self.data)[0]]
        reach_m = max(contact.tire.radius_m for contact in self.contacts) + 0.1
        low_m, high_m = min(x) - reach_m, max(x) + reach_m + travel_m
        snapshot = []
        for rut in self.ruts:
            first = max(math.floor((low_m - rut.start_m) / rut.spacing_m) - rut.first_node, 0)
            last = max(math.ceil((high_m - rut.start_m) / rut.spacing_m) - rut.first_node + 1, first)
            held = slice(first, last)
            snapshot.append((held, rut.sinkage_nodes_m[held].copy()))
        return snapshot

    def roll(self, room: int, limit: int, stops, step: int, travel_m: float = math.inf) -> None:
        """Roll out from the data's state, row ``step``, at most ``room`` rows and ``limit`` steps, the travel
        slide at most ``travel_m`` forward (else rolled out again a quarter as far), and none past a row at which
        ``stops(states, first row)`` ends the run (rolled out again to it), nor past a MuJoCo warning (stepped then
        one at a time, so that ``_check_warnings`` names the step)."""
        from mujoco import rollout  # here: runs on the analytic model do not load it

        mj_model, data = self.mj_model, self.data
        start = np.empty(self.states.shape[1])
        mujoco.mj_getState(mj_model, data, start, self.spec)
        if stops(start[None], step)[0]:
            self._keep(start[None], None)
            return
        count = max(1, min(room, limit))
        if math.isfinite(travel_m):
            # A bound on the speed over the chunk: the travel slide's armature holds a constant speed (to well
            # within 10 %), a driven vehicle may gain some.
            speed_mps = abs(float(data.qvel[self.travel]))
            speed_bound_mps = 1.5 * max(speed_mps, self.target_mps) + 1.0 if self.driven else 1.1 * speed_mps + 0.1
            count = max(1, min(count, int(travel_m / (speed_bound_mps * mj_model.opt.timestep))))
        saved = self._rut_snapshot(travel_m)
        warmstart = data.qacc_warmstart.copy()  # not in the physics state; mj_step carries it from step to step
        # The rows: the start, then the states rolled out, written in place after it (no copy of the chunk).
        rows = np.empty((1, count + 1, start.size))
        rows[0, 0] = start
        sensors = np.empty((1, count, mj_model.nsensordata))
        rollout.rollout(
            mj_model,
            data,
            start[None],
            nstep=count,
            initial_warmstart=warmstart[None],
            state=rows[:, 1:],
            sensordata=sensors,
        )
        states, sensors = rows[0, 1:], sensors[0]
        stopping = np.flatnonzero(stops(states[:-1], step + 1))
        end = int(stopping[0]) + 1 if stopping.size else None
        warned = bool(np.any(data.warning.number))
        travel_at = self.qpos_at + self.travel
        too_far = float(states[-1][travel_at] - start[travel_at]) > travel_m
        if end is None and not warned and not too_far:
            self._keep(rows[0, :-1], sensors)
            return
        # Back to the chunk's start; roll out or step as far as the reference steps.
        for rut, (held, before) in zip(self.ruts, saved, strict=True):
            rut.sinkage_nodes_m[held] = before
        mujoco.mj_setState(mj_model, data, start, self.spec)
        data.qacc_warmstart[:] = warmstart
        for warning in data.warning:  # none before the chunk: _check_warnings stops at the first
            warning.number = 0
        if end is not None or not warned:  # the same steps, fewer: to the stop row (a warning past it is not met)
            del rows, states, sensors  # or a quarter as far
            self.roll(end if end is not None else max(1, count // 4), limit, stops, step, travel_m)
            return
        kept_states, kept_sensors = np.empty((count, start.size)), np.empty((count, mj_model.nsensordata))
        for k in range(count):
            mujoco.mj_getState(mj_model, data, kept_states[k], self.spec)
            mujoco.mj_step(mj_model, data)
            _check_warnings(data, step + k, kept_states[k][0], mj_model.opt.timestep)
            kept_sensors[k] = data.sensordata
        self._keep(kept_states, kept_sensors)


def _start_bound(mj_model: mujoco.MjModel, data: mujoco.MjData, tracks: list[BoundContact], controller) -> None:
    """The first row's outputs at the data's state, with the driver's first command; then its first update, as in
    the reference's first pass, which the plugin's advance does from then on."""
    mujoco.mj_forward(mj_model, data)
    for track in tracks:
        track.start(data)
    if controller is not None:
        speed_mps = float(data.qvel[mj_model.joint("travel").dofadr[0]])
        _drive_first_step(tracks, controller, speed_mps, mj_model.opt.timestep)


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


def _native_normal_forces(
    mj_model: mujoco.MjModel, data: mujoco.MjData, wheel_ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each wheel's contact force along the contact normals and its vertical component, N (native contact)."""
    normal, vertical = np.zeros(len(wheel_ids)), np.zeros(len(wheel_ids))
    wrench = np.zeros(6)
    for index in range(data.ncon):
        contact = data.contact[index]
        bodies = (mj_model.geom_bodyid[contact.geom[0]], mj_model.geom_bodyid[contact.geom[1]])
        for wheel, wheel_id in enumerate(wheel_ids):
            if wheel_id in bodies:
                mujoco.mj_contactForce(mj_model, data, index, wrench)
                normal[wheel] += wrench[0]
                vertical[wheel] += abs(contact.frame[2]) * wrench[0]  # the normal's z share (frame row 0)
    return normal, vertical
