"""MuJoCo glue: run a scenario on the generated quarter-car or half-car model.

With ``mjcf`` (model generation) and ``native_law`` (the compiled contact), one of
the three modules of ``snowcontact.multibody``, the only package that imports
MuJoCo. Ground contact is either
``wong`` (MuJoCo contact disabled; a passive callback sets each wheel's vertical
force from ``snow.contact_law``) or ``native`` (MuJoCo's own contact of the
round tyre collider on the ground and bump meshes, bare ground only).

The callback is a method of a per-simulation ``WongContact`` that reads, but
never writes, its rut memory: MuJoCo calls it inside every ``mj_forward`` and at
each RK4 stage. The run loop commits the rut once per step. ``passive_callback``
installs it and always removes it, also when an exception flies. A compiled
contact can replace ``WongContact`` as long as it offers ``callback``,
``evaluate`` and ``commit``; ``snowcontact.multibody.native_law`` is that replacement.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, get_args

import mujoco
import numpy as np

from snowcontact.errors import ParameterError, SimulationDiverged, check_choice, check_physical
from snowcontact.multibody import mjcf
from snowcontact.params import HalfCar, VehicleCorner
from snowcontact.quarter_car import PROGRESS_EVERY_STEPS, static_overlap_m
from snowcontact.result import Result
from snowcontact.scenario import Scenario
from snowcontact.snow import RutMemory, local_contact_law
from snowcontact.terrain import CircularBump, FlatGround

MUJOCO_MODELS: tuple[str, ...] = ("quarter-mujoco", "half-mujoco")
GroundContact = Literal["wong", "native"]
GROUND_CONTACTS: tuple[str, ...] = get_args(GroundContact)
BACKENDS: tuple[str, ...] = ("compiled", "python")
SURFACE_SPACING_M = 5e-4
"""Grid of the wheel-following surface the callback interpolates (well below any feature)."""


@contextlib.contextmanager
def passive_callback(callback) -> Iterator[None]:
    """Install a Python ``mjcb_passive`` for the block and always remove it.

    The callback is process-wide: refuse to replace another one (a Python
    callback serves one simulation at a time; concurrent runs use the compiled one).
    """
    previous = mujoco.get_mjcb_passive()
    if previous is not None:
        raise RuntimeError("an mjcb_passive callback is already installed: run concurrent simulations compiled")
    mujoco.set_mjcb_passive(callback)
    try:
        yield
    finally:
        mujoco.set_mjcb_passive(previous)


class WongContact:
    """Snow contact of one simulation's wheels: sampled surface, law and rut.

    Args:
        scenario: gives the snow law, wheel-following profile and contact side.
        wheel_body_ids: MuJoCo body id of each wheel, shape (n,).
        tire_radius_m: unloaded tyre radius, m.
        rut: plastic rut memory shared by the wheels, or None (elastic snow).
        start_m, end_m: track extent the wheels cover, m.
    """

    def __init__(
        self,
        scenario: Scenario,
        wheel_body_ids: np.ndarray,
        tire_radius_m: float,
        rut: RutMemory | None,
        start_m: float,
        end_m: float,
    ) -> None:
        self.tire_stiffness_n_per_m = scenario.corner.tire_stiffness_n_per_m
        self.unilateral = scenario.unilateral
        self.wheel_body_ids = np.asarray(wheel_body_ids, dtype=int)
        self.tire_radius_m = tire_radius_m
        self.rut = rut
        self.surface_x_m = np.arange(start_m, end_m + SURFACE_SPACING_M, SURFACE_SPACING_M)
        self.track = scenario.track(self.surface_x_m)
        self.virgin_surface_m = self.track.virgin_surface_m

    def surface_m(self, x_m: np.ndarray) -> np.ndarray:
        """Virgin snow surface on the wheel-following profile, m."""
        return np.interp(x_m, self.surface_x_m, self.virgin_surface_m)

    def rut_m(self, x_m: np.ndarray) -> np.ndarray:
        if self.rut is None:
            return np.zeros_like(x_m)
        return np.array([self.rut.sinkage_m(x) for x in x_m])

    def evaluate(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(normal force N, sinkage m) per wheel for wheel centres at (x, z): pure."""
        overlap = self.surface_m(wheel_x_m) - (wheel_z_m - self.tire_radius_m)
        track = self.track
        snow = tuple(
            np.interp(wheel_x_m, self.surface_x_m, values)
            for values in (track.max_sinkage_m, track.kappa_per_m, track.log_kappa_max_sinkage)
        )
        return local_contact_law(overlap, self.rut_m(wheel_x_m), snow, self.tire_stiffness_n_per_m, self.unilateral)

    def wheel_positions(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        centres = data.xpos[self.wheel_body_ids]
        return centres[:, 0].copy(), centres[:, 2].copy()

    def callback(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """mjcb_passive: add each wheel's vertical tyre force to qfrc_passive."""
        x_m, z_m = self.wheel_positions(data)
        force_n, _ = self.evaluate(x_m, z_m)
        for body_id, force in zip(self.wheel_body_ids, force_n, strict=True):
            mujoco.mj_applyFT(
                model, data, np.array([0.0, 0.0, force]), np.zeros(3), data.xpos[body_id], body_id, data.qfrc_passive
            )

    def commit(self, x0_m, x1_m, sinkage0_m, sinkage1_m) -> None:
        """Press the rut under each wheel over one completed step."""
        if self.rut is None:
            return
        for values in zip(x0_m, x1_m, sinkage0_m, sinkage1_m, strict=True):
            self.rut.commit(*values)


@functools.lru_cache(maxsize=8)
def _native_solref(model: str, corner: VehicleCorner) -> str:
    if model == "quarter-mujoco":
        return mjcf.native_solref(lambda solref: mjcf.quarter_car_xml(corner, solref), corner)
    half = HalfCar.from_front_corner(corner)
    return mjcf.native_solref(lambda solref: mjcf.half_car_xml(half, solref), corner)


@functools.lru_cache(maxsize=32)
def _bump_stl(bump: CircularBump) -> bytes:
    return mjcf.mesh_bytes(mjcf.bump_mesh(bump))


def build_model(scenario: Scenario, model: str, ground_contact: str) -> mujoco.MjModel:
    """Compile the vehicle of model kind ``model`` for this scenario's corner, on its ground."""
    check_choice("model", model, MUJOCO_MODELS)
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    corner = scenario.corner
    solref = _native_solref(model, corner)
    if model == "quarter-mujoco":
        vehicle = mjcf.quarter_car_xml(corner, solref)
    else:
        vehicle = mjcf.half_car_xml(HalfCar.from_front_corner(corner), solref)
    bump = scenario.ground if isinstance(scenario.ground, CircularBump) else None
    meshes = {"bump.stl": _bump_stl(bump)} if bump is not None else {}
    scene = mjcf.scene_xml("vehicle.xml", bump, "bump.stl" if bump else None, scenario.snow.depth_m)
    mj_model = mjcf.compile_scene(vehicle, scene, meshes)
    mj_model.opt.timestep = scenario.dt_s
    if ground_contact == "wong":
        mj_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return mj_model


def _check_warnings(data: mujoco.MjData, step: int) -> None:
    for index, warning in enumerate(data.warning):
        if warning.number:
            name = mujoco.mjtWarning(index).name
            raise SimulationDiverged(data.time, step, f"MuJoCo warning {name}", warning.lastinfo)


@dataclass
class PreparedRun:
    """A MuJoCo run set up at its initial static equilibrium, ready to step.

    Attributes:
        mj_model, data: the compiled scene and its state.
        contact: the snow contact of its wheels.
        wheel_prefixes: ``[""]`` or ``["front_", "rear_"]``.
        steps: steps to the end of the run.
    """

    mj_model: mujoco.MjModel
    data: mujoco.MjData
    contact: WongContact
    wheel_prefixes: list[str]
    steps: int


def check_ground_contact(scenario: Scenario, ground_contact: str) -> None:
    """Refuse what native MuJoCo contact cannot do: snow, a pulling tyre, a wheel-following profile, other grounds."""
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    if ground_contact == "native" and not scenario.snow.is_bare:
        raise ParameterError("ground_contact", ground_contact, "wong when snow_depth_m > 0 (native is bare ground)")
    if ground_contact == "native" and not scenario.unilateral:
        raise ParameterError("tire_contact", scenario.tire_contact, "unilateral with native contact")
    if ground_contact == "native" and scenario.profile != "point":
        raise ParameterError("profile", scenario.profile, "point with native contact (the mesh shapes the contact)")
    if ground_contact == "native" and not isinstance(scenario.ground, CircularBump | FlatGround):
        raise ParameterError("ground_contact", ground_contact, "wong for grounds other than flat or a bump")


def prepare_run(
    scenario: Scenario, model: str = "quarter-mujoco", ground_contact: str = "wong", rut: RutMemory | None = None
) -> PreparedRun:
    """Build the scene, the contact and the static initial state of a run (see ``simulate_mujoco``)."""
    check_ground_contact(scenario, ground_contact)
    mj_model = build_model(scenario, model, ground_contact)
    data = mujoco.MjData(mj_model)
    corner = scenario.corner
    prefixes = mjcf.wheel_prefixes(mj_model)
    wheel_ids = np.array([mj_model.body(f"{p}wheel").id for p in prefixes])
    front_x0 = mj_model.body(f"{prefixes[0]}carrier").pos[0]
    wheel_offsets = np.array([mj_model.body(f"{p}carrier").pos[0] for p in prefixes]) - front_x0
    wheelbase = -wheel_offsets[-1]
    distance_m = scenario.distance_m + wheelbase
    if scenario.snow.memory == "plastic" and rut is None:
        rut = RutMemory(-wheelbase - 1.0, distance_m + 1.0)
    elif scenario.snow.memory == "elastic":
        rut = None
    contact = WongContact(scenario, wheel_ids, corner.tire_radius_m, rut, -wheelbase - 1.0, distance_m + 1.0)
    if len(prefixes) == 2:
        half_car = HalfCar.from_front_corner(corner)
        corners = [half_car.front, half_car.rear]
    else:
        corners = [corner]
    if rut is not None:
        # The vehicle arrived rolling in its own front track: the run-in behind x = 0 holds the front
        # wheel's static rut, so the rear wheel starts in it instead of dropping into it at x = 0.
        law = scenario.snow_law_at(0.0)
        static_sinkage = float(law.sinkage_at_pressure_m(corners[0].static_ground_pressure_pa))
        rut.commit(rut.start_m, 0.0, static_sinkage, static_sinkage)
    _set_initial_state(mj_model, data, scenario, contact, corners, wheel_offsets, front_x0)
    steps = round(distance_m / scenario.speed_mps / scenario.dt_s)
    return PreparedRun(mj_model, data, contact, prefixes, steps)


def simulate_mujoco(
    scenario: Scenario,
    model: str = "quarter-mujoco",
    ground_contact: str = "wong",
    rut: RutMemory | None = None,
    backend: str = "compiled",
    progress=None,
) -> Result:
    """Run a scenario on the MuJoCo quarter-car or half-car.

    The half-car's front wheel starts at x = 0 and runs ``wheelbase`` further than
    ``scenario.distance_m`` so that the rear wheel covers the whole scenario too;
    the rear wheel follows on the same track and, with plastic snow, in the
    front wheel's rut. Pass ``rut`` to run again over old ruts (multi-pass).
    ``backend`` ``compiled`` (default) installs the native snow callback of
    ``snowcontact.multibody.native_law``; ``python`` the Python one (same law, the reference).
    ``progress(steps_done, steps)`` is called now and then by the step loop (a
    native rollout runs at once).

    Raises:
        ParameterError: native contact asked for on snow.
        SimulationDiverged: a non-finite state or a MuJoCo warning.
    """
    check_choice("backend", backend, BACKENDS)
    run = prepare_run(scenario, model, ground_contact, rut)
    mj_model, data, contact, prefixes, steps = run.mj_model, run.data, run.contact, run.wheel_prefixes, run.steps
    if ground_contact == "wong" and backend == "compiled" and contact.rut is None:
        time_s, qpos, sensors = _rollout(mj_model, data, contact, steps)
    else:
        time_s, qpos, sensors = _step_loop(mj_model, data, contact, steps, ground_contact, backend, progress)
    _check_finite(time_s, sensors)
    _check_warnings(data, steps)

    wheel_x = np.column_stack([sensors[:, mj_model.sensor(f"{p}wheel_pos").adr[0]] for p in prefixes])
    wheel_z = np.column_stack([sensors[:, mj_model.sensor(f"{p}wheel_pos").adr[0] + 2] for p in prefixes])
    n_wheels = len(prefixes)
    extra = sensors[:, mj_model.nsensordata :]
    force, sinkage = extra[:, :n_wheels], extra[:, n_wheels:]
    gravity = -mj_model.opt.gravity[2]
    accel_cg = sensors[:, mj_model.sensor("chassis_acc").adr[0] + 2] - gravity
    wheel_accel = np.column_stack([sensors[:, mj_model.sensor(f"{p}wheel_acc").adr[0] + 2] for p in prefixes]) - gravity
    check_physical(
        time_s,
        {
            "normal_force_n": force,
            "sinkage_m": sinkage,
            "qpos": qpos,
            "body_accel_mps2": accel_cg,
            "wheel_accel_mps2": wheel_accel,
        },
        float(contact.track.max_sinkage_m.max()),  # the deepest z_w on the sampled track
        scenario.unilateral or ground_contact == "native",
    )
    heave = mj_model.joint("heave")
    body = {"body_z_m": qpos[:, heave.qposadr[0]] + mj_model.body("chassis").pos[2]}
    if model == "half-mujoco":
        body["pitch_rad"] = qpos[:, mj_model.joint("pitch").qposadr[0]]
        body["body_accel_cg_mps2"] = accel_cg
        body["body_accel_seat_mps2"] = sensors[:, mj_model.sensor("seat_acc").adr[0] + 2] - gravity
    else:
        body["body_accel_mps2"] = accel_cg
    ground = scenario.ground.elevation_m(wheel_x)
    surface = contact.surface_m(wheel_x) - sinkage
    wheels = {
        wheel_name(prefix): {
            "x_m": wheel_x[:, i],
            "ground_m": ground[:, i],
            "surface_m": surface[:, i],
            "normal_force_n": force[:, i],
            "sinkage_m": sinkage[:, i],
            "wheel_z_m": wheel_z[:, i],
            "wheel_accel_mps2": wheel_accel[:, i],
        }
        for i, prefix in enumerate(prefixes)
    }
    return Result(model, time_s, wheel_x[:, 0], wheels, body, scenario)


def wheel_name(prefix: str) -> str:
    """The result's name of the wheel whose MJCF names start with ``prefix`` (``front`` for the quarter-car)."""
    return prefix.removesuffix("_") or "front"


def _step_loop(mj_model, data, contact, steps, ground_contact, backend, progress=None):
    """Step by step, committing the rut after every step.

    Returns (time, qpos, rows of sensor data followed by each wheel's normal force and sinkage).
    """
    wheel_ids = contact.wheel_body_ids
    n_wheels, n_sensors = len(wheel_ids), mj_model.nsensordata
    time_s = np.empty(steps + 1)
    qpos = np.empty((steps + 1, mj_model.nq))
    sensors = np.empty((steps + 1, n_sensors + 2 * n_wheels))
    previous = None
    with contextlib.ExitStack() as stack:
        if ground_contact == "wong" and backend == "compiled":
            from snowcontact.multibody.native_law import native_callback

            stack.enter_context(native_callback(contact, mj_model, data))
        elif ground_contact == "wong":
            stack.enter_context(passive_callback(contact.callback))
        for step in range(steps + 1):
            if progress is not None and step % PROGRESS_EVERY_STEPS == 0:
                progress(step, steps)
            mujoco.mj_forward(mj_model, data)
            if ground_contact == "native":
                force, sinkage = _native_normal_forces(mj_model, data, wheel_ids), np.zeros(n_wheels)
            else:
                x, z = contact.wheel_positions(data)
                force, sinkage = contact.evaluate(x, z)
                if previous is not None:
                    contact.commit(previous[0], x, previous[1], sinkage)
                previous = (x, sinkage)
            time_s[step], qpos[step] = data.time, data.qpos
            sensors[step, :n_sensors] = data.sensordata
            sensors[step, n_sensors : n_sensors + n_wheels] = force
            sensors[step, n_sensors + n_wheels :] = sinkage
            if not np.all(np.isfinite(data.qacc)):
                raise SimulationDiverged(data.time, step, "MuJoCo qacc", float(np.max(np.abs(data.qacc))))
            _check_warnings(data, step)
            if step < steps:
                mujoco.mj_step(mj_model, data)
    return time_s, qpos, sensors


def _rollout(mj_model, data, contact, steps):
    """All steps in one native mujoco.rollout with the compiled callback (elastic snow: nothing to commit).

    Sensor values of a step are those of the state it starts from, so ``steps + 1``
    steps give the outputs of states 0 ... steps.
    """
    from mujoco import rollout

    from snowcontact.multibody.native_law import native_callback

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, data, initial, spec)
    with native_callback(contact, mj_model, data):
        states, sensors = rollout.rollout(mj_model, data, initial[None], nstep=steps + 1)
    trajectory = np.concatenate([initial[None], states[0, :steps]])
    sensors = sensors[0]
    positions = [
        sensors[:, mj_model.sensor(f"{p}wheel_pos").adr[0] + np.array([0, 2])] for p in mjcf.wheel_prefixes(mj_model)
    ]
    wheel_x = np.column_stack([p[:, 0] for p in positions])
    wheel_z = np.column_stack([p[:, 1] for p in positions])
    force, sinkage = contact.evaluate(wheel_x, wheel_z)
    return trajectory[:, 0], trajectory[:, 1 : 1 + mj_model.nq], np.concatenate([sensors, force, sinkage], axis=1)


def _check_finite(time_s: np.ndarray, sensors: np.ndarray) -> None:
    bad = ~np.all(np.isfinite(sensors), axis=1)
    if np.any(bad):
        step = int(np.argmax(bad))
        raise SimulationDiverged(float(time_s[step]), step, "MuJoCo sensor data", float("nan"))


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


def _set_initial_state(mj_model, data, scenario, contact, corners, wheel_offsets, front_x0) -> None:
    """Static equilibrium at the start (report eq. 3), rolling at the scenario speed."""
    speed = scenario.speed_mps
    data.qpos[mj_model.joint("travel").qposadr[0]] = -front_x0
    data.qvel[mj_model.joint("travel").dofadr[0]] = speed
    for prefix, corner in zip(mjcf.wheel_prefixes(mj_model), corners, strict=True):
        spin = mj_model.joint(f"{prefix}spin").dofadr[0]
        data.qvel[spin] = speed / (corner.tire_radius_m - corner.static_tire_deflection_m)
    centre_z = []
    for offset, corner in zip(wheel_offsets, corners, strict=True):
        x = np.array([offset])
        overlap = static_overlap_m(scenario.snow_law_at(offset), corner, float(contact.rut_m(x)[0]))
        centre_z.append(float(contact.surface_m(x)[0]) + corner.tire_radius_m - overlap)
    ride_height = corners[0].ride_height_m
    body_z0 = mj_model.body("chassis").pos[2]
    if len(corners) == 1:
        data.qpos[mj_model.joint("heave").qposadr[0]] = centre_z[0] + ride_height - body_z0
        return
    # Both suspensions at their static length: heave and pitch from the two wheel heights.
    front_x = front_x0
    wheelbase = -wheel_offsets[-1]
    sin_pitch = (centre_z[1] - centre_z[0]) / wheelbase
    pitch = math.asin(sin_pitch)
    cg_z = centre_z[0] + front_x * sin_pitch + ride_height * math.cos(pitch)
    data.qpos[mj_model.joint("heave").qposadr[0]] = cg_z - body_z0
    data.qpos[mj_model.joint("pitch").qposadr[0]] = pitch
