"""A MuJoCo run set up to step: its scene, the contact of each wheel track, and the static start.

``prepare_run`` turns a resolved run (``runs.resolve_run``) into a ``PreparedRun``: the compiled scene
(``scenes.build_model``), one ``WongContact`` per wheel track with its ruts (or a snow field's strips), and the
state at the initial static equilibrium (report eq. 3), rolling at the scenario's speed.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from scipy.optimize import brentq, root, root_scalar

from snowcontact.errors import ParameterError
from snowcontact.models import Model
from snowcontact.multibody import mjcf
from snowcontact.multibody.contact import WongContact
from snowcontact.multibody.scenes import build_model, shared_model
from snowcontact.multibody.track import WINDOW_MARGIN_M
from snowcontact.quarter_car import static_overlap_m
from snowcontact.scenario import Scenario
from snowcontact.snow import RutMemory, SnowField
from snowcontact.tire import tire_static_deflection_m

if TYPE_CHECKING:
    from snowcontact.runs import ResolvedRun
    from snowcontact.vehicles import VehicleCorner


@dataclass
class PreparedRun:
    """A MuJoCo run set up at its initial static equilibrium, ready to step.

    Attributes:
        mj_model, data: the compiled scene and its state.
        contacts: the snow contact of each wheel track (the full car's left and right; one for the others),
            each of the wheels on it, front to rear, in the same snow and rut.
        wheel_prefixes: the model's wheels in body order: ``[""]``, ``["front_", "rear_"]`` or ``FULL_CAR_WHEELS``.
        steps: steps to the end of the run at the set speed.
        end_m: where the front wheel's run ends, m.
        tracks: each contact's side and its wheels (indices of ``wheel_prefixes``), as ``_tracks`` gives them.
    """

    mj_model: mujoco.MjModel
    data: mujoco.MjData
    contacts: list[WongContact]
    wheel_prefixes: list[str]
    steps: int
    end_m: float
    tracks: list[tuple[str, list[int]]]

    @property
    def row_wheels(self) -> list[int]:
        """Where each of the model's wheels comes in the step loops' rows, which take the wheels track by track."""
        row_order = [wheel for _, wheels in self.tracks for wheel in wheels]
        return [row_order.index(wheel) for wheel in range(len(self.wheel_prefixes))]

    @property
    def contact(self) -> WongContact:
        """The contact of a one-track vehicle (quarter- and half-car)."""
        (contact,) = self.contacts
        return contact


def prepare_run(run: ResolvedRun) -> PreparedRun:
    """Build the scene, the contact of each wheel track and the static initial state of a resolved run.

    The model's front wheel starts at x = 0 and runs a wheelbase further than ``scenario.distance_m``, so that
    the rear wheel covers the whole scenario too; the wheels behind follow on the same track and, on plastic
    snow, in the ruts of the wheels ahead. A track longer than the wheelbase, the wheels' reach and
    ``window_ahead_m`` is held in a moving window (``WongContact.follow``), with the run's own rut: its memory
    does not grow with its length. On a snow ``field`` (plastic snow, instead of ``rut``), each wheel track runs
    at its wheels' lateral position plus ``lateral_offset_m`` and meets and presses the field's strips under
    it, step by step.
    """
    scenario, setup, ground_contact = run.scenario, run.setup, run.ground_contact
    field, lateral_offset_m = run.field, run.lateral_offset_m
    mj_model = build_model(scenario, run.model.name, ground_contact, setup)
    data = mujoco.MjData(mj_model)
    corner = scenario.corner
    prefixes = mjcf.wheel_prefixes(mj_model)
    front_x0, wheel_offsets, distance_m = _front_wheel_run(scenario, mj_model)
    wheelbase = -float(np.min(wheel_offsets))
    start_m, end_m = -wheelbase - 1.0, distance_m + 1.0
    # Native contact reads no samples: it keeps the whole track for the outputs' surface.
    window_m = None if ground_contact == "native" else wheelbase + 2 * (corner.tire_radius_m + WINDOW_MARGIN_M)
    ahead_m = run.window_ahead_m
    window_m = None if window_m is None or window_m + ahead_m >= end_m - start_m else window_m + ahead_m
    corners = run.model.corners(corner)
    tracks = _tracks(run.model, prefixes)
    strips: list[list[RutMemory]] = [[] for _ in tracks]
    caps: list[np.ndarray | None] = [None for _ in tracks]
    ys = [float(mj_model.body(f"{prefixes[wheels[0]]}carrier").pos[1]) + lateral_offset_m for _, wheels in tracks]
    if field is not None:
        ruts, strips, caps = _field_tracks(field, scenario, ys, start_m, end_m)
    else:
        ruts = [run.rut] * len(tracks) if run.rut is None or isinstance(run.rut, RutMemory) else list(run.rut)
        given = [rut for rut in ruts if rut is not None and scenario.snow.memory == "plastic"]  # elastic: unused
        for rut in given:  # beyond its nodes a wheel would press nothing
            if rut.x_m[0] > start_m or rut.x_m[-1] < end_m:
                raise ParameterError(
                    "rut", f"x in [{rut.x_m[0]:g}, {rut.x_m[-1]:g}] m", f"covering the run's [{start_m:g}, {end_m:g}] m"
                )
    contacts = []
    for (side, wheels), y_m, track_rut, track_strips, track_caps in zip(tracks, ys, ruts, strips, caps, strict=True):
        # Offset across the lane, a track runs on the ground of its own line (a 2-D survey's).
        track_scenario = scenario.at_y(y_m) if lateral_offset_m else scenario.on_side(side)
        if scenario.snow.memory == "plastic" and track_rut is None:
            track_rut = RutMemory(start_m, end_m if window_m is None else start_m + window_m)
        elif scenario.snow.memory == "elastic":
            track_rut = None
        wheel_ids = np.array([mj_model.body(f"{prefixes[w]}wheel").id for w in wheels])
        windowed = ruts[0] is None and window_m is not None
        memory = field if field is not None else track_rut  # what the wheels ahead of this run pressed
        ahead = 0 if memory is None else memory.wheels_through
        contact = WongContact(track_scenario, setup, wheel_ids, track_rut, start_m, end_m, window_m, windowed, ahead)
        contact.ruts.field_strips, contact.ruts.field_caps_m = track_strips, track_caps
        if track_rut is not None:
            _press_run_in(contact, track_scenario, setup, corners[wheels[0]], start_m, end_m, window_m)
        if setup.drive == "torque":
            static_body_z_m = corner.tire_radius_m - tire_static_deflection_m(corner, setup) + corner.ride_height_m
            contact.belly_body_id = mj_model.body("chassis").id
            middle_x_m = front_x0 - wheelbase / 2  # mid-wheelbase, in the chassis frame (CG at 0)
            contact.belly_offset_m = np.array([middle_x_m, 0.0, -(static_body_z_m - corner.ground_clearance_m)])
        contacts.append(contact)
    _set_initial_state(mj_model, data, scenario, contacts, tracks, corners, wheel_offsets, front_x0)
    return PreparedRun(mj_model, data, contacts, prefixes, _steps_over(scenario, distance_m), distance_m, tracks)


def _field_tracks(field: SnowField, scenario: Scenario, track_y_m: list[float], start_m: float, end_m: float):
    """Each track's rut on a snow field (its footprint's mean), the strips under it and their z_w per node."""
    if field.x_m[0] > start_m or field.x_m[-1] < end_m:
        raise ParameterError(
            "field", f"x in [{field.x_m[0]:g}, {field.x_m[-1]:g}] m", f"covering the run's [{start_m:g}, {end_m:g}] m"
        )
    width = scenario.corner.tire_width_m
    rows = [field.rows_under(y, width) for y in track_y_m]
    return (
        [field.track(y, width) for y in track_y_m],
        [field.strips[r] for r in rows],
        [field.max_sinkage_m[r] for r in rows],
    )


def _tracks(model: Model, prefixes: list[str]) -> list[tuple[str, list[int]]]:
    """The model's wheel tracks: (side, its wheels front to rear, as indices of ``prefixes``); a side's wheels are
    those whose MJCF names carry it (``front_left_``), every wheel is on the one track ``both``."""
    return [(side, [i for i, p in enumerate(prefixes) if side == "both" or side in p]) for side in model.tracks]


def _press_run_in(contact, scenario, setup, front_corner, start_m, end_m, window_m) -> None:
    """The vehicle arrived rolling in its own front track: the run-in behind x = 0 holds the front wheel's
    static rut, so the wheels behind start in it instead of dropping into it at x = 0."""
    if setup.tire_model == "point" or setup.ray_count == 1:
        law = scenario.snow_law_at(0.0)
        static_sinkage = float(law.sinkage_at_pressure_m(front_corner.static_ground_pressure_pa))
    else:
        probe = WongContact(scenario, setup, contact.wheel_body_ids[:1], None, start_m, end_m, window_m)
        static_sinkage = _static_height_m(probe, np.zeros(1), 0, front_corner, sinkage=True)[1]
    # The front wheel's own past: in the rut and in what the wheels behind meet, not in what it meets.
    contact.ruts.press(0, lambda pressed: pressed.commit(start_m, 0.0, static_sinkage, static_sinkage))


def _front_wheel_run(scenario: Scenario, mj_model: mujoco.MjModel) -> tuple[float, np.ndarray, float]:
    """The front wheel's x in the chassis frame, each wheel's x from the front wheel (0, -wheelbase), and the
    front wheel's run: the scenario's distance plus the wheelbase, so that the rear wheel covers it too, m."""
    prefixes = mjcf.wheel_prefixes(mj_model)
    front_x0 = mj_model.body(f"{prefixes[0]}carrier").pos[0]
    wheel_offsets = np.array([mj_model.body(f"{p}carrier").pos[0] for p in prefixes]) - front_x0
    return front_x0, wheel_offsets, scenario.distance_m - float(np.min(wheel_offsets))


def _steps_over(scenario: Scenario, distance_m: float) -> int:
    return round(distance_m / scenario.speed_mps / scenario.dt_s)


def run_steps(run: ResolvedRun) -> int:
    """The steps of this run at its set speed, ``prepare_run(run).steps``, without setting it up."""
    mj_model = shared_model(run.scenario, run.model.name, run.ground_contact, run.setup)
    return _steps_over(run.scenario, _front_wheel_run(run.scenario, mj_model)[2])


STATICS_KEPT = 4096
"""Static heights a process keeps (``_static_height_m``): a sweep's crossings share their starts (the same
snow, tyre and load at other speeds or with an obstacle further on), each solve costs tens of ms."""
_kept_statics: dict[bytes, list] = {}


def _static_height_m(
    contact: WongContact,
    wheel_x_m: np.ndarray,
    wheel: int,
    corner: VehicleCorner,
    digest: bytes | None = None,
    sinkage: bool = False,
) -> float | tuple[float, float]:
    """Height of one wheel's centre standing at rest under its static load (the others off the ground), m; with
    ``sinkage``, (height, the wheel's sinkage there, m).

    The radial tyre's statics have no closed form: Newton's method on the vertical ground force with the rays'
    own Jacobian, from the point tyre's closed form (report eq. 3), converges in 4-5 evaluations; where it does
    not (a wheel starting in the air, a kink between rays), ``brentq`` over every height the wheel can have.
    A solve is kept, keyed on everything it reads (``WongContact.inputs_digest``, or ``digest`` if the caller has
    it, the wheels, the load and the first guess), and a later one of the same inputs takes it: the same height
    and sinkage, bit for bit.
    """
    clear = contact.window.surface_m(wheel_x_m) + contact.tire.radius_m + 1.0
    load_n = corner.static_load_n
    top = float(clear[wheel]) - 1.0
    deepest = top - contact.tire.radius_m / 2 - float(np.max(contact.window.track.max_sinkage_m))
    x = wheel_x_m[wheel : wheel + 1]
    law = contact.scenario.snow_law_at(float(x[0]))
    guess = top - static_overlap_m(law, corner, float(contact.ruts.rut_m(x)[0]))
    key = (digest or contact.inputs_digest()) + repr((wheel_x_m.tolist(), wheel, load_n, guess)).encode()
    kept = _kept_statics.get(key)
    if kept is None:
        kept = [_solve_static_height_m(contact, wheel_x_m, wheel, clear, load_n, guess, deepest, top), None]
        if len(_kept_statics) >= STATICS_KEPT:
            del _kept_statics[next(iter(_kept_statics))]  # the oldest
        _kept_statics[key] = kept
    if not sinkage:
        return kept[0]
    if kept[1] is None:
        z = clear.copy()
        z[wheel] = kept[0]
        kept[1] = float(contact.evaluate(wheel_x_m, z).sinkage_m[wheel])
    return kept[0], kept[1]


def _solve_static_height_m(contact, wheel_x_m, wheel, clear, load_n, guess, deepest, top) -> float:
    """``_static_height_m``'s solve: Newton from ``guess``, else ``brentq`` over [deepest, top]."""

    def excess(z_m: float) -> tuple[float, float]:
        z = clear.copy()
        z[wheel] = z_m
        forces = contact.evaluate(wheel_x_m, z)
        return float(forces.fz_n[wheel]) - load_n, float(forces.ray_jacobian[wheel, 1, 1])

    with warnings.catch_warnings():  # a zero derivative (the wheel in the air) is the fallback's case
        warnings.simplefilter("ignore", RuntimeWarning)
        newton = root_scalar(excess, x0=guess, fprime=True, method="newton", xtol=1e-12)
    if newton.converged and deepest <= newton.root <= top:
        return float(newton.root)
    return brentq(lambda z_m: excess(z_m)[0], deepest, top, xtol=1e-12)


def _set_initial_state(mj_model, data, scenario, contacts, tracks, corners, wheel_offsets, front_x0) -> None:
    """Static equilibrium at the start (report eq. 3), rolling at the scenario speed."""
    speed = scenario.speed_mps
    data.qpos[mj_model.joint("travel").qposadr[0]] = -front_x0
    data.qvel[mj_model.joint("travel").dofadr[0]] = speed
    setup = contacts[0].setup
    for prefix, corner in zip(mjcf.wheel_prefixes(mj_model), corners, strict=True):
        spin = mj_model.joint(f"{prefix}spin").dofadr[0]
        data.qvel[spin] = speed / (corner.tire_radius_m - tire_static_deflection_m(corner, setup))
    centre_z = np.zeros(len(corners))
    for contact, (_, wheels) in zip(contacts, tracks, strict=True):
        offsets = np.asarray(wheel_offsets[wheels], float)
        digest = contact.inputs_digest() if contact.tire.ray_count > 1 else None  # the track's wheels share it
        for index, wheel in enumerate(wheels):
            corner, x = corners[wheel], offsets[index : index + 1]
            if contact.tire.ray_count == 1:  # one ray on the level start: the report's closed form (eq. 3)
                law = contact.scenario.snow_law_at(float(x[0]))  # its own track's snow
                overlap = static_overlap_m(law, corner, float(contact.ruts.rut_m(x)[0]))
                centre_z[wheel] = float(contact.window.surface_m(x)[0]) + corner.tire_radius_m - overlap
            else:
                centre_z[wheel] = _static_height_m(contact, offsets, index, corner, digest)
    _place_body(mj_model, data, tracks, corners, wheel_offsets, front_x0, centre_z)
    if setup.drive == "torque":
        _rest_on_the_belly(mj_model, data, contacts, tracks, corners, wheel_offsets)


def _place_body(mj_model, data, tracks, corners, wheel_offsets, front_x0, centre_z) -> None:
    """The body on wheels whose centres stand at ``centre_z``, every suspension at its static length."""
    ride_height = corners[0].ride_height_m
    body_z0 = mj_model.body("chassis").pos[2]
    if len(corners) == 1:
        data.qpos[mj_model.joint("heave").qposadr[0]] = centre_z[0] + ride_height - body_z0
        return
    # Every suspension at its static length: heave and pitch from the front and rear wheel heights, roll
    # (positive lifts the left side, +y) from the left and right ones.
    front, rear = wheel_offsets == 0.0, wheel_offsets != 0.0
    front_z, rear_z = float(np.mean(centre_z[front])), float(np.mean(centre_z[rear]))
    wheelbase = -float(np.min(wheel_offsets))
    sin_pitch = (rear_z - front_z) / wheelbase
    pitch = math.asin(sin_pitch)
    cg_z = front_z + front_x0 * sin_pitch + ride_height * math.cos(pitch)
    data.qpos[mj_model.joint("heave").qposadr[0]] = cg_z - body_z0
    data.qpos[mj_model.joint("pitch").qposadr[0]] = pitch
    if len(tracks) > 1:
        (_, left), (_, right) = tracks
        track_width = float(np.ptp([mj_model.body(f"{p}carrier").pos[1] for p in mjcf.wheel_prefixes(mj_model)]))
        sin_roll = (float(np.mean(centre_z[left])) - float(np.mean(centre_z[right]))) / track_width
        data.qpos[mj_model.joint("roll").qposadr[0]] = math.asin(sin_roll)


def _rest_on_the_belly(mj_model, data, contacts, tracks, corners, wheel_offsets) -> None:
    """Where the belly meets the snow at the tyres' statics (deep snow), the statics with its support: the snow
    carries part of the vehicle on its belly, through the wheel centres (``WheelForces.belly_load_n``), so each
    tyre carries its static load less its share and the body stands higher, pressing the belly less. Solved for
    the body's heave, pitch and roll (those it has) with every suspension at its static length
    (``scipy.optimize.root``): the wheels' loads balance the weight and its moments. A quarter or half car rests
    so with every wheel at its own load; a full car on snow that differs from side to side keeps the part of its
    wheels' excess that twists the body (one wheel pair's against the other's), which its suspension would take
    up. Nothing changes where the belly stays clear."""
    mujoco.mj_kinematics(mj_model, data)  # the body as the tyres' statics placed it (_set_initial_state)
    if not any(contact.belly_forces_n(*contact.belly_point(data))[0] > 0.0 for contact in contacts):
        return  # the belly clears the snow (found without evaluating the tyres: every driven run's start asks)
    names = [
        name for name in ("heave", "pitch", "roll") if mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0
    ]
    body_qpos = np.array([mj_model.joint(name).qposadr[0] for name in names])
    weights_n = np.array([corner.static_load_n for corner in corners])
    arms = [np.ones(len(corners))]  # of the weight, and of its moments about the front axle and the centre line
    if "pitch" in names:
        arms.append(np.asarray(wheel_offsets, float) / -float(np.min(wheel_offsets)))
    if "roll" in names:
        (_, left), (_, right) = tracks
        lateral = np.zeros(len(corners))
        lateral[left], lateral[right] = 1.0, -1.0
        arms.append(lateral)

    def imbalance(body: np.ndarray) -> np.ndarray:
        """The wheels' loads on tyres and belly less their weights, and their moments, with the body at ``body``."""
        data.qpos[body_qpos] = body
        mujoco.mj_kinematics(mj_model, data)
        loads = np.zeros(len(corners))
        for contact, (_, wheels) in zip(contacts, tracks, strict=True):
            x, z = contact.wheel_positions(data)
            forces = contact.evaluate(x, z, contact.belly_point(data))
            loads[wheels] = forces.fz_n + forces.belly_load_n
        excess = (loads - weights_n) / weights_n.sum()
        return np.array([arm @ excess for arm in arms])

    start = data.qpos[body_qpos].copy()
    solution = root(imbalance, start, method="hybr", tol=1e-13)
    if not solution.success:
        raise ArithmeticError(f"no static rest on the belly from the body's {names} = {start}: {solution.message}")
    data.qpos[body_qpos] = solution.x
