"""MuJoCo glue: run a scenario on the generated quarter-car, half-car or full car model.

With ``mjcf`` (model generation) and ``native_law`` (the compiled contact), one of
the three modules of ``snowcontact.multibody``, the only package that imports
MuJoCo. Ground contact is either
``wong`` (MuJoCo contact disabled; a passive callback applies each wheel's ground
force from the tyre model of ``snowcontact.tire`` on the snow law, and drives the
wheels) or ``native`` (MuJoCo's own contact of the round tyre collider on the
ground and bump meshes, bare ground only).

The callback is a method of a ``WongContact`` per wheel track that reads, but
never writes, its rut memory: MuJoCo calls it inside every ``mj_forward`` and at
each RK4 stage. The step loop commits the rut once per step, between steps, and
moves the contact's track window on along long routes; it yields the run in
blocks of rows (``mujoco_blocks``). ``passive_callback`` installs the Python
callback and always removes it, also when an exception flies.
``snowcontact.multibody.native_law`` computes the same forces and runs the same
step loop in native code (the default, ``backend="compiled"``).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import mujoco
import numpy as np
from scipy.optimize import brentq

from snowcontact.drive import SpeedController
from snowcontact.errors import ParameterError, SimulationDiverged, check_choice, check_physical, check_positive
from snowcontact.multibody import calibration, mjcf
from snowcontact.params import BELLY_WIDTH_M, snow_strength_pa
from snowcontact.quarter_car import PROGRESS_EVERY_STEPS, static_overlap_m
from snowcontact.result import Result, SnowFieldFrames
from snowcontact.scenario import Scenario, TrackSamples
from snowcontact.snow import (
    RutMemory,
    SnowCover,
    SnowField,
    compaction_resistance_n,
    compaction_work_j_per_m2,
    footprint_mean_m,
)
from snowcontact.terrain import CircularBump, FlatGround, bump_mesh
from snowcontact.tire import (
    MIN_RAY_INCIDENCE,
    VehicleSetup,
    point_tire,
    radial_tire,
    ray_forces,
    rolling_resistance_n,
    tire_static_deflection_m,
    traction_limit_n,
)
from snowcontact.vehicles import FullCar, HalfCar, VehicleCorner

MUJOCO_MODELS: tuple[str, ...] = ("quarter-mujoco", "half-mujoco", "full-mujoco")
GroundContact = Literal["wong", "native"]
GROUND_CONTACTS: tuple[str, ...] = get_args(GroundContact)
BACKENDS: tuple[str, ...] = ("compiled", "python")
SURFACE_SPACING_M = 5e-4
"""Grid of the wheel-following surface the callback interpolates (well below any feature)."""
WINDOW_AHEAD_M = 50.0
"""How far a long run's wheels travel between moves of its track window, m: a run holds the surface, snow and
rut of about this much track, whatever its length."""
WINDOW_MARGIN_M = 1.0
"""Track a window keeps beyond the wheels' reach (a tyre radius) behind the rear wheel and ahead of the front, m."""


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


@dataclass(frozen=True)
class WheelForces:
    """What the ground does to each wheel at one state, each of shape (..., wheels).

    Attributes:
        fx_n, fz_n: the force applied at the wheel centre (ground reaction, traction
            and resistance together), N.
        normal_force_n: the ground's normal reaction (its rays' resultant for the radial tyre), N.
        sinkage_m: rut depth under the wheel (the deepest column of the radial tyre), m.
        longitudinal_force_n: ground force along the track, + forward (``fx_n``), N.
        motion_resistance_n: rolling plus compaction resistance, N.
        traction_n: tractive force of the ground on the driven wheel, N.
        column_x_m, column_sinkage_m: the radial tyre's columns, shape (..., wheels, rays),
            or None for the point tyre; a column not loaded carries NaN sinkage.
        ray_force_n: the radial tyre's force along each ray, shape (..., wheels, rays), or None.
    """

    fx_n: np.ndarray
    fz_n: np.ndarray
    normal_force_n: np.ndarray
    sinkage_m: np.ndarray
    motion_resistance_n: np.ndarray
    traction_n: np.ndarray
    column_x_m: np.ndarray | None = None
    column_sinkage_m: np.ndarray | None = None
    ray_force_n: np.ndarray | None = None

    @property
    def longitudinal_force_n(self) -> np.ndarray:
        return self.fx_n


class WongContact:
    """Snow contact of one simulation's wheels: sampled surface, tyre, law and rut.

    Args:
        scenario: gives the snow law, wheel-following profile and contact side.
        setup: tyre model, force direction and drive.
        wheel_body_ids: MuJoCo body id of each wheel, shape (n,).
        rut: plastic rut memory shared by the wheels, or None (elastic snow).
        start_m, end_m: track extent the wheels cover, m.
        window_m: length of track held sampled at once, m (None: all of it); ``follow`` moves it on.
        windowed_rut: the rut is this run's own and holds the window's nodes only (``RutMemory.advance``).
    """

    def __init__(
        self,
        scenario: Scenario,
        setup: VehicleSetup,
        wheel_body_ids: np.ndarray,
        rut: RutMemory | None,
        start_m: float,
        end_m: float,
        window_m: float | None = None,
        windowed_rut: bool = False,
    ) -> None:
        corner = scenario.corner
        if setup.tire_model == "radial" and setup.ray_count == 1:  # one ray straight down: the point tyre
            setup = dataclasses.replace(setup, tire_model="point", contact_force="vertical")
        self.setup = setup
        self.tire_stiffness_n_per_m = corner.tire_stiffness_n_per_m
        self.contact_area_m2 = corner.contact_area_m2
        self.tire_width_m = corner.tire_width_m
        self.unilateral = scenario.unilateral
        self.wheel_body_ids = np.asarray(wheel_body_ids, dtype=int)
        self.tire_radius_m = corner.tire_radius_m
        self.tire = radial_tire(corner, setup.ray_count) if setup.tire_model == "radial" else point_tire(corner)
        self.rut = rut
        self.windowed_rut = windowed_rut
        # What each wheel meets: the rut before this run and the presses of the wheels ahead of it,
        # not its own (a point tyre's compaction resistance is the snow it compacts anew).
        self.met_ruts = None if rut is None else [rut.copy() for _ in self.wheel_body_ids]
        self.field_strips: list[RutMemory] = []
        """On a snow field: the strips under the wheels' footprint, which they press (``press``)."""
        self.field_caps_m: np.ndarray | None = None
        """On a snow field: those strips' z_w per node, (strips, nodes), the deepest each can be pressed, m."""
        self.scenario = scenario
        """The one-track scenario of this track (``Scenario.on_side``, ``at_y``)."""
        self.track_start_m = float(start_m)
        self.track_samples = math.ceil((end_m - start_m) / SURFACE_SPACING_M) + 1
        samples = self.track_samples
        if window_m is not None:
            samples = min(samples, math.ceil(window_m / SURFACE_SPACING_M))
        self.first_sample = 0
        self.track, fields = self._samples(0, samples)
        self.virgin_surface_m = self.track.virgin_surface_m
        self.surface_x_m, self.surface_slope = fields["surface_x_m"], fields["surface_slope"]
        self.strength_pa, self.snow_top_m = fields["strength_pa"], fields["snow_top_m"]
        self.scenario_speed_mps = scenario.speed_mps
        self.rolling_radius_m = self.tire.radius_m - tire_static_deflection_m(corner, self.setup)
        """Radius the wheel rolls on at the static load on flat rigid ground, m: drive torque = traction x this."""
        self.traction_command_n = np.zeros(len(self.wheel_body_ids))
        self.belly_width_m = BELLY_WIDTH_M * len(self.wheel_body_ids) / 4
        """The model's share of the belly's width (a quarter per corner), m."""
        self.belly_body_id: int | None = None
        self.belly_offset_m = np.zeros(3)
        """The belly point in the body frame: under its middle at the static clearance, m (set by ``prepare_run``)."""
        """Tractive force each wheel's drive asks for, N: an input set by the run loop before each step."""

    def _samples(self, first: int, count: int) -> tuple[TrackSamples, dict[str, np.ndarray]]:
        """The track's samples ``first`` ... ``first + count - 1``: each what the whole track's sampling gives."""
        scenario, spacing = self.scenario, SURFACE_SPACING_M
        # One sample more on each side inside the track: np.gradient's central differences at the window's ends.
        low, high = max(first - 1, 0), min(first + count + 1, self.track_samples)
        x = self.track_start_m + spacing * np.arange(low, high)
        track = scenario.track(x)
        inside = slice(first - low, first - low + count)
        fields = {
            "surface_x_m": x,
            "surface_slope": np.gradient(track.virgin_surface_m, x),
            "strength_pa": snow_strength_pa(scenario.local_snow(x)[1]),
            "snow_top_m": scenario.snow_top_m(x),  # virgin snow between the tracks, over the ground: the belly's
        }
        window = TrackSamples(*(getattr(track, f.name)[inside].copy() for f in dataclasses.fields(track)))
        return window, {name: values[inside].copy() for name, values in fields.items()}

    @property
    def move_at_m(self) -> float:
        """Where the front wheel's centre asks for the window to move (inf: it holds the rest of the track), m."""
        if self.first_sample + self.surface_x_m.size >= self.track_samples:
            return math.inf
        return float(self.surface_x_m[-1]) - self.tire.radius_m - WINDOW_MARGIN_M

    def follow(self, rear_x_m: float) -> None:
        """Move the track window (and a windowed rut) on to begin ``WINDOW_MARGIN_M`` behind the rear wheel's
        reach: the samples and nodes behind it are never read again."""
        spacing, count = SURFACE_SPACING_M, self.surface_x_m.size
        first = math.floor((rear_x_m - self.tire.radius_m - WINDOW_MARGIN_M - self.track_start_m) / spacing)
        first = min(first, self.track_samples - count)
        if first <= self.first_sample:
            return
        track, fields = self._samples(first, count)
        for name in (f.name for f in dataclasses.fields(track)):  # in place: the compiled contact reads them
            getattr(self.track, name)[:] = getattr(track, name)
        for name, values in fields.items():
            getattr(self, name)[:] = values
        self.first_sample = first
        if self.windowed_rut:
            for rut in (self.rut, *self.met_ruts):
                rut.advance(float(self.surface_x_m[0]))

    def surface_m(self, x_m: np.ndarray) -> np.ndarray:
        """Virgin snow surface on the wheel-following profile, m."""
        return np.interp(x_m, self.surface_x_m, self.virgin_surface_m)

    def rut_m(self, x_m: np.ndarray, rut: RutMemory | None = None) -> np.ndarray:
        rut = self.rut if rut is None else rut
        if rut is None:
            return np.zeros_like(x_m)
        return rut.sinkage_at_m(x_m)

    def _sample(self, x_m: np.ndarray, values: np.ndarray) -> np.ndarray:
        return np.interp(x_m, self.surface_x_m, values)

    def _snow(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        track = self.track
        return tuple(
            self._sample(x_m, values)
            for values in (track.max_sinkage_m, track.kappa_per_m, track.log_kappa_max_sinkage)
        )

    def belly_drag_n(self, belly_x_m, belly_z_m) -> np.ndarray:
        """Drag of the snow on the belly at (x, z), N: Bekker compaction by a plate of ``belly_width_m``.

        The belly compacts the virgin snow between the tracks that rises above it,
        at most down to z_w. Its vertical support is not modelled (the run is
        flagged high-centred once it happens).
        """
        penetration = np.maximum(self._sample(belly_x_m, self.snow_top_m) - belly_z_m, 0.0)
        max_sinkage = self._sample(belly_x_m, self.track.max_sinkage_m)
        pressed = np.minimum(penetration, max_sinkage)
        work = compaction_work_j_per_m2(pressed, max_sinkage, self._sample(belly_x_m, self.strength_pa))
        return self.belly_width_m * work

    def belly_point(self, data: mujoco.MjData) -> tuple[float, float] | None:
        """World (x, z) of the belly, m; None when the model has no body set (``prepare_run`` sets it)."""
        if self.belly_body_id is None:
            return None
        point = data.xpos[self.belly_body_id] + data.xmat[self.belly_body_id].reshape(3, 3) @ self.belly_offset_m
        return float(point[0]), float(point[2])

    def evaluate(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly=None) -> WheelForces:
        """The ground's forces on wheel centres at (x, z), shape (..., wheels), and on the belly at ``belly``
        ((x, z), driven runs): pure."""
        wheel_x_m, wheel_z_m = np.asarray(wheel_x_m, dtype=float), np.asarray(wheel_z_m, dtype=float)
        tire, setup = self.tire, self.setup
        columns = None
        if setup.tire_model == "radial":
            sin_angle, cos_angle = np.sin(tire.angle_rad), np.cos(tire.angle_rad)
            tip_x = wheel_x_m[..., None] + tire.radius_m * sin_angle
            overlap = self.surface_m(tip_x) - (wheel_z_m[..., None] - tire.radius_m * cos_angle)
            slope = self._sample(tip_x, self.surface_slope)
            incidence = np.maximum(cos_angle + slope * sin_angle, MIN_RAY_INCIDENCE)
            column_x = tip_x - np.maximum(overlap, 0.0) / incidence * sin_angle
            rays = ray_forces(
                overlap,
                cos_angle,
                sin_angle,
                slope,
                tire.stiffness_n_per_m,
                tire.column_area_m2,
                self._snow(column_x),
                self.rut_m(column_x),
                self.tire_stiffness_n_per_m,
                self.contact_area_m2,
                self.unilateral,
            )
            ray_fx, fz = rays.fx_n.sum(axis=-1), rays.fz_n.sum(axis=-1)
            normal = np.hypot(ray_fx, fz)
            in_contact = rays.fz_n > 0.0
            # The deepest loaded column; a wheel in the air stands over the rut under its centre.
            loaded_sinkage = np.where(in_contact, rays.sinkage_m, -np.inf).max(axis=-1)
            sinkage = np.where(np.isfinite(loaded_sinkage), loaded_sinkage, self.rut_m(wheel_x_m))
            area = np.sum(in_contact * tire.column_area_m2, axis=-1)
            columns = (column_x, np.where(in_contact, rays.sinkage_m, np.nan), rays.normal_force_n)
        else:
            overlap = self.surface_m(wheel_x_m) - (wheel_z_m - tire.radius_m)
            if setup.contact_force == "normal":
                angle = np.arctan(self._sample(wheel_x_m, self.surface_slope))
                cos_angle, sin_angle, slope = np.cos(angle), np.sin(angle), np.tan(angle)
            else:
                cos_angle, sin_angle, slope = 1.0, 0.0, 0.0
            rays = ray_forces(
                overlap,
                cos_angle,
                sin_angle,
                slope,
                tire.stiffness_n_per_m[0],
                tire.column_area_m2[0],
                self._snow(wheel_x_m),
                self.rut_m(wheel_x_m),
                self.tire_stiffness_n_per_m,
                self.contact_area_m2,
                self.unilateral,
            )
            ray_fx, fz, normal, sinkage = rays.fx_n, rays.fz_n, rays.normal_force_n, rays.sinkage_m
            area = np.where(fz > 0.0, self.contact_area_m2, 0.0)
        max_sinkage = self._sample(wheel_x_m, self.track.max_sinkage_m)
        resistance = rolling_resistance_n(normal)
        if self.rut is not None:
            met = np.stack([self.rut_m(wheel_x_m[..., i], rut) for i, rut in enumerate(self.met_ruts)], axis=-1)
            resistance = resistance + compaction_resistance_n(
                self.tire_width_m, sinkage, met, max_sinkage, self._sample(wheel_x_m, self.strength_pa)
            )
        if setup.drive == "torque":
            limit = traction_limit_n(normal, area, max_sinkage > 0.0)
            traction = np.clip(self.traction_command_n, -limit, limit)
            # The radial tyre's rays already push back on what they compact: only rolling resistance is added.
            applied = resistance if setup.tire_model == "point" else rolling_resistance_n(normal)
            if belly is not None:  # shared by the wheels, which carry the body
                belly_share = self.belly_drag_n(*belly) / len(self.wheel_body_ids)
                resistance, applied = resistance + belly_share, applied + belly_share
            fx = ray_fx + traction - applied
        else:
            traction = np.zeros_like(fz)
            fx = ray_fx
        return WheelForces(fx, fz, normal, sinkage, resistance, traction, *(columns or ()))

    def wheel_positions(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        centres = data.xpos[self.wheel_body_ids]
        return centres[:, 0].copy(), centres[:, 2].copy()

    def callback(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """mjcb_passive: add each wheel's ground force, applied at its centre, to qfrc_passive."""
        x_m, z_m = self.wheel_positions(data)
        forces = self.evaluate(x_m, z_m, self.belly_point(data))
        for body_id, fx, fz in zip(self.wheel_body_ids, forces.fx_n, forces.fz_n, strict=True):
            mujoco.mj_applyFT(
                model, data, np.array([fx, 0.0, fz]), np.zeros(3), data.xpos[body_id], body_id, data.qfrc_passive
            )

    def commit(self, x0_m, x1_m, before: WheelForces, after: WheelForces) -> None:
        """Press the rut under each wheel over one completed step, and into the ruts the wheels behind meet."""
        if self.rut is None:
            return
        for wheel, values in enumerate(zip(x0_m, x1_m, before.sinkage_m, after.sinkage_m, strict=True)):
            if after.column_x_m is None:
                self.press(wheel, lambda rut, values=values: rut.commit(*values))
            else:
                loaded = np.flatnonzero(np.isfinite(after.column_sinkage_m[wheel]))
                if loaded.size == 0:
                    continue
                footprint = slice(loaded[0], loaded[-1] + 1)
                x, sinkage = after.column_x_m[wheel, footprint], after.column_sinkage_m[wheel, footprint]
                keep = np.isfinite(sinkage)
                self.press(wheel, lambda rut, x=x[keep], sinkage=sinkage[keep]: rut.press(x, sinkage))

    def press(self, wheel: int, pressing) -> None:
        """What a wheel leaves, ``pressing(rut) -> (first, last) nodes pressed or None``: it presses the rut and
        the ruts the wheels behind it meet, not the one it meets itself. On a snow field it presses the strips
        under its footprint instead, each at most to its own z_w, and those ruts take their new mean over the
        nodes pressed."""
        behind = [self.rut, *self.met_ruts[wheel + 1 :]]
        if not self.field_strips:
            for rut in behind:
                pressing(rut)
            return
        spans = [pressing(strip) for strip in self.field_strips]
        if spans[0] is None:
            return
        first, last = spans[0]
        lo, hi = first - self.rut.first_node, last - self.rut.first_node + 1
        for strip, cap in zip(self.field_strips, self.field_caps_m, strict=True):
            np.minimum(strip.sinkage_nodes_m[lo:hi], cap[lo:hi], out=strip.sinkage_nodes_m[lo:hi])
        mean = footprint_mean_m(self.field_strips, first, last)
        for rut in behind:
            rut.sinkage_nodes_m[first - rut.first_node : last - rut.first_node + 1] = mean


@functools.lru_cache(maxsize=8)
def _native_solref(model: str, corner: VehicleCorner) -> str:
    if model == "quarter-mujoco":
        return calibration.native_solref(lambda solref: mjcf.quarter_car_xml(corner, solref), corner)
    half = HalfCar.from_front_corner(corner)
    if model == "full-mujoco":
        return calibration.native_solref(lambda solref: mjcf.full_car_xml(FullCar.from_half_car(half), solref), corner)
    return calibration.native_solref(lambda solref: mjcf.half_car_xml(half, solref), corner)


def warm_up(model: str, corner: VehicleCorner) -> None:
    """Do now what the first run of this vehicle in this process would do first: compile the native snow contact
    and step loop (numba, about 10 s), with a short run on plastic snow. Processes forked afterwards inherit them."""
    from snowcontact.scenario import obstacle_scenario

    check_choice("model", model, MUJOCO_MODELS)
    reach_m = corner.tire_radius_m
    snow = SnowCover(0.05, memory="plastic")
    short = obstacle_scenario(corner, "flat", run_up_m=reach_m, run_out_m=reach_m, snow=snow)
    simulate_mujoco(short, model, setup=VehicleSetup.as_in_report())


@functools.lru_cache(maxsize=32)
def _bump_stl(bump: CircularBump) -> bytes:
    return mjcf.mesh_bytes(bump_mesh(bump))


MODEL_CACHE_SIZE = 128
"""Compiled models a process keeps (about 0.3 MB each): every bump and snow depth of a 10,000-crossing sweep."""


@functools.lru_cache(maxsize=MODEL_CACHE_SIZE)
def _compiled_model(
    model: str,
    corner: VehicleCorner,
    bump: CircularBump | None,
    snow_depth_m: float,
    dt_s: float,
    ground_contact: str,
    driven: bool,
    cab_mounts: bool,
) -> mujoco.MjModel:
    """The compiled scene of these inputs, which are all that ``build_model`` reads of a scenario and setup."""
    solref = _native_solref(model, corner)
    if model == "quarter-mujoco":
        vehicle = mjcf.quarter_car_xml(corner, solref, driven=driven)
    elif model == "full-mujoco":
        full = FullCar.from_half_car(HalfCar.from_front_corner(corner))
        vehicle = mjcf.full_car_xml(full, solref, driven=driven, cab_mounts=cab_mounts)
    else:
        vehicle = mjcf.half_car_xml(HalfCar.from_front_corner(corner), solref, driven=driven)
    meshes = {"bump.stl": _bump_stl(bump)} if bump is not None else {}
    scene = mjcf.scene_xml("vehicle.xml", bump, "bump.stl" if bump else None, snow_depth_m)
    mj_model = mjcf.compile_scene(vehicle, scene, meshes)
    mj_model.opt.timestep = dt_s
    if ground_contact == "wong":
        mj_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return mj_model


def build_model(
    scenario: Scenario, model: str, ground_contact: str, setup: VehicleSetup | None = None
) -> mujoco.MjModel:
    """Compile the vehicle of model kind ``model`` for this scenario's corner, on its ground.

    Compiling the MJCF is most of a short run's set-up, and a sweep meets the same
    few vehicles, bumps and snow depths again and again: the compiled model is
    kept per process and each call gets its own copy (``mj_copyModel``, the same
    numbers), so a caller may change its options without touching later runs.
    """
    check_choice("model", model, MUJOCO_MODELS)
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    return copy.copy(_shared_model(scenario, model, ground_contact, setup))


def _shared_model(scenario: Scenario, model: str, ground_contact: str, setup: VehicleSetup | None) -> mujoco.MjModel:
    """The process's compiled model of this scenario: only to read (``build_model`` gives a copy to run)."""
    driven = setup is not None and setup.drive == "torque"
    cab_mounts = setup is None or setup.cab_mounts
    bump = scenario.ground if isinstance(scenario.ground, CircularBump) else None
    corner, depth_m, dt_s = scenario.corner, scenario.snow.depth_m, scenario.dt_s
    return _compiled_model(model, corner, bump, depth_m, dt_s, ground_contact, driven, cab_mounts)


def _check_warnings(data: mujoco.MjData, step: int) -> None:
    if not np.any(data.warning.number):  # a view of the counters: the loop below costs 0.2 ms a step
        return
    for index, warning in enumerate(data.warning):
        if warning.number:
            name = mujoco.mjtWarning(index).name
            raise SimulationDiverged(data.time, step, f"MuJoCo warning {name}", warning.lastinfo)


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


def for_setup(scenario: Scenario, setup: VehicleSetup) -> Scenario:
    """The scenario as this tyre meets it: the radial tyre's rays meet the ground itself (``point`` profile);
    wheel-following profiles are for point tyres."""
    if setup.tire_model == "radial" and scenario.profile != "point":
        return dataclasses.replace(scenario, profile="point")
    return scenario


def check_ground_contact(scenario: Scenario, ground_contact: str, setup: VehicleSetup | None = None) -> None:
    """Refuse what a contact cannot do: native MuJoCo contact on snow, a pulling tyre, a wheel-following
    profile, other grounds or a driven or radial tyre."""
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    setup = VehicleSetup() if setup is None else setup
    if ground_contact == "native" and not scenario.snow.is_bare:
        raise ParameterError("ground_contact", ground_contact, "wong when snow_depth_m > 0 (native is bare ground)")
    if ground_contact == "native" and not scenario.unilateral:
        raise ParameterError("tire_contact", scenario.tire_contact, "unilateral with native contact")
    if ground_contact == "native" and scenario.profile != "point":
        raise ParameterError("profile", scenario.profile, "point with native contact (the mesh shapes the contact)")
    if ground_contact == "native" and not isinstance(scenario.ground, CircularBump | FlatGround):
        raise ParameterError("ground_contact", ground_contact, "wong for grounds other than flat or a bump")
    if setup.tire_model == "radial" and not scenario.unilateral:
        raise ParameterError("tire_contact", scenario.tire_contact, "unilateral with the radial tyre (its rays push)")
    if ground_contact == "native" and (setup.tire_model, setup.drive) != ("point", "constant-speed"):
        raise ParameterError(
            "ground_contact", ground_contact, "wong with a radial tyre or torque drive (native is the round collider)"
        )


def prepare_run(
    scenario: Scenario,
    model: str = "quarter-mujoco",
    ground_contact: str = "wong",
    rut: RutMemory | Sequence[RutMemory] | None = None,
    setup: VehicleSetup | None = None,
    window_ahead_m: float = WINDOW_AHEAD_M,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
) -> PreparedRun:
    """Build the scene, the contact and the static initial state of a run (see ``simulate_mujoco``).

    A track longer than the wheelbase, the wheels' reach and ``window_ahead_m`` is held in a moving window
    (``WongContact.follow``), with the run's own rut: its memory does not grow with its length. On a snow
    ``field`` (plastic snow, instead of ``rut``), each wheel track runs at its wheels' lateral position plus
    ``lateral_offset_m`` and meets and presses the field's strips under it, step by step.
    """
    setup = VehicleSetup() if setup is None else setup
    scenario = for_setup(scenario, setup)
    check_ground_contact(scenario, ground_contact, setup)
    mj_model = build_model(scenario, model, ground_contact, setup)
    data = mujoco.MjData(mj_model)
    corner = scenario.corner
    prefixes = mjcf.wheel_prefixes(mj_model)
    front_x0, wheel_offsets, distance_m = _front_wheel_run(scenario, mj_model)
    wheelbase = -float(np.min(wheel_offsets))
    start_m, end_m = -wheelbase - 1.0, distance_m + 1.0
    # Native contact reads no samples: it keeps the whole track for the outputs' surface.
    window_m = None if ground_contact == "native" else wheelbase + 2 * (corner.tire_radius_m + WINDOW_MARGIN_M)
    window_m = None if window_m is None or window_m + window_ahead_m >= end_m - start_m else window_m + window_ahead_m
    corners = _corners(model, corner)
    tracks = _tracks(prefixes)
    strips: list[list[RutMemory]] = [[] for _ in tracks]
    caps: list[np.ndarray | None] = [None for _ in tracks]
    ys = [float(mj_model.body(f"{prefixes[wheels[0]]}carrier").pos[1]) + lateral_offset_m for _, wheels in tracks]
    if field is not None:
        ruts, strips, caps = _field_tracks(field, scenario, rut, ys, start_m, end_m)
    else:
        ruts = [rut] * len(tracks) if rut is None or isinstance(rut, RutMemory) else list(rut)
    if len(ruts) != len(tracks):
        raise ParameterError("rut", f"{len(ruts)} ruts", f"one per wheel track ({len(tracks)}: left, right)")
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
        contact = WongContact(track_scenario, setup, wheel_ids, track_rut, start_m, end_m, window_m, windowed)
        contact.field_strips, contact.field_caps_m = track_strips, track_caps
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


def _field_tracks(field: SnowField, scenario: Scenario, rut, track_y_m: list[float], start_m: float, end_m: float):
    """Each track's rut on a snow field (its footprint's mean), the strips under it and their z_w per node."""
    if rut is not None:
        raise ParameterError("rut", "a rut", "None on a snow field (the field is the snow's memory)")
    if scenario.snow.memory != "plastic":
        raise ParameterError("snow_memory", scenario.snow.memory, "plastic on a snow field")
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


def _corners(model: str, corner: VehicleCorner) -> list[VehicleCorner]:
    """Each wheel's corner, in the model's body order."""
    if model == "quarter-mujoco":
        return [corner]
    half = HalfCar.from_front_corner(corner)
    if model == "full-mujoco":
        return list(FullCar.from_half_car(half).corners)
    return [half.front, half.rear]


def _tracks(prefixes: list[str]) -> list[tuple[str, list[int]]]:
    """The wheel tracks: (side, its wheels front to rear, as indices of ``prefixes``)."""
    if prefixes == list(mjcf.FULL_CAR_WHEELS):
        return [(side, [i for i, p in enumerate(prefixes) if side in p]) for side in ("left", "right")]
    return [("both", list(range(len(prefixes))))]


def _press_run_in(contact, scenario, setup, front_corner, start_m, end_m, window_m) -> None:
    """The vehicle arrived rolling in its own front track: the run-in behind x = 0 holds the front wheel's
    static rut, so the wheels behind start in it instead of dropping into it at x = 0."""
    if setup.tire_model == "point" or setup.ray_count == 1:
        law = scenario.snow_law_at(0.0)
        static_sinkage = float(law.sinkage_at_pressure_m(front_corner.static_ground_pressure_pa))
    else:
        probe = WongContact(scenario, setup, contact.wheel_body_ids[:1], None, start_m, end_m, window_m)
        x0 = np.zeros(1)
        z0 = _static_height_m(probe, x0, 0, front_corner.static_load_n)
        static_sinkage = float(probe.evaluate(x0, np.array([z0])).sinkage_m[0])
    # The front wheel's own past: in the rut and in what the wheels behind meet, not in what it meets.
    contact.press(0, lambda pressed: pressed.commit(start_m, 0.0, static_sinkage, static_sinkage))


def _front_wheel_run(scenario: Scenario, mj_model: mujoco.MjModel) -> tuple[float, np.ndarray, float]:
    """The front wheel's x in the chassis frame, each wheel's x from the front wheel (0, -wheelbase), and the
    front wheel's run: the scenario's distance plus the wheelbase, so that the rear wheel covers it too, m."""
    prefixes = mjcf.wheel_prefixes(mj_model)
    front_x0 = mj_model.body(f"{prefixes[0]}carrier").pos[0]
    wheel_offsets = np.array([mj_model.body(f"{p}carrier").pos[0] for p in prefixes]) - front_x0
    return front_x0, wheel_offsets, scenario.distance_m - float(np.min(wheel_offsets))


def _steps_over(scenario: Scenario, distance_m: float) -> int:
    return round(distance_m / scenario.speed_mps / scenario.dt_s)


def run_steps(
    scenario: Scenario, model: str = "quarter-mujoco", ground_contact: str = "wong", setup: VehicleSetup | None = None
) -> int:
    """The steps of this run at its set speed, ``prepare_run(...).steps``, without setting it up."""
    check_choice("model", model, MUJOCO_MODELS)
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    setup = VehicleSetup() if setup is None else setup
    scenario = for_setup(scenario, setup)
    return _steps_over(scenario, _front_wheel_run(scenario, _shared_model(scenario, model, ground_contact, setup))[2])


def simulate_mujoco(
    scenario: Scenario,
    model: str = "quarter-mujoco",
    ground_contact: str = "wong",
    rut: RutMemory | Sequence[RutMemory] | None = None,
    backend: str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    window_ahead_m: float = WINDOW_AHEAD_M,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
) -> Result:
    """Run a scenario on the MuJoCo quarter-car, half-car or full car.

    The half-car's front wheel starts at x = 0 and runs ``wheelbase`` further than
    ``scenario.distance_m`` so that the rear wheel covers the whole scenario too;
    the rear wheel follows on the same track and, with plastic snow, in the
    front wheel's rut. Pass ``rut`` to run again over old ruts (multi-pass); the full car takes one per
    wheel track (left, right). Or pass a ``SnowField`` as ``field``: the run meets and presses its strips
    under each track, ``lateral_offset_m`` to the left of the vehicle's centre line.
    ``setup`` (default ``VehicleSetup()``: radial tyre, torque drive) sets the tyre,
    the force direction and the drive; with ``drive="torque"`` the run ends when the
    front wheel reaches the end or the vehicle stops (``Result.stopped_at_m``).
    ``backend`` ``compiled`` (default) runs the step loop and the snow contact in
    native code (``snowcontact.multibody.native_law``), ``python`` in Python (the
    same forces and steps, the reference).
    ``progress(steps_done, steps)`` is called between blocks of steps.
    ``mujoco_blocks`` gives the same run block by block; ``window_ahead_m`` sets the track window
    (``prepare_run``).

    Raises:
        ParameterError: native contact asked for on snow.
        SimulationDiverged: a non-finite state or a MuJoCo warning.
    """
    blocks = mujoco_blocks(
        scenario, model, ground_contact, rut, backend, progress, setup, window_ahead_m, field, lateral_offset_m
    )
    return Result.concatenate(list(blocks))


def mujoco_blocks(
    scenario: Scenario,
    model: str = "quarter-mujoco",
    ground_contact: str = "wong",
    rut: RutMemory | Sequence[RutMemory] | None = None,
    backend: str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    window_ahead_m: float = WINDOW_AHEAD_M,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
) -> Iterator[Result]:
    """``simulate_mujoco``'s run as consecutive blocks of at most ``BLOCK_STEPS`` rows, each a ``Result``
    (the last carries ``stopped_at_m``): a consumer that writes and forgets them holds one block at a time.

    With a ``field`` and ``frame_interval_s``, the blocks are that long (at most ``BLOCK_STEPS``, and cut where
    the track window moves) and each carries the field's surface at its end (``Result.snow_field``; the first
    also the field as the run found it): the ruts as they grow.
    """
    check_choice("backend", backend, BACKENDS)
    setup = VehicleSetup() if setup is None else setup
    scenario = for_setup(scenario, setup)
    block_steps = BLOCK_STEPS
    if frame_interval_s is not None:
        check_positive("frame_interval_s", frame_interval_s)
        if field is None:
            raise ParameterError("frame_interval_s", frame_interval_s, "None without a snow field")
        block_steps = min(max(round(frame_interval_s / scenario.dt_s), 1), BLOCK_STEPS)
    run = prepare_run(scenario, model, ground_contact, rut, setup, window_ahead_m, field, lateral_offset_m)
    frames = None if frame_interval_s is None else ([float(run.data.time)], [_frame_level_m(field)])
    first_step = 0
    for rows, stopped_at_m in _step_blocks(run, ground_contact, backend, progress, block_steps):
        block = _result_block(run, scenario, model, ground_contact, setup, rows, stopped_at_m, first_step)
        if frames is not None:
            if not frames[0] or rows["time"][-1] > frames[0][-1]:  # a first block of one row is the start's frame
                frames[0].append(float(rows["time"][-1]))
                frames[1].append(_frame_level_m(field))
            block = dataclasses.replace(block, snow_field=_field_frames(field, *frames) if frames[0] else None)
            frames = ([], [])
        yield block
        first_step += rows["time"].size


FRAME_INTERVAL_S = 0.1
"""Time between recorded frames of a snow field, s (recordings may space them more on long runs)."""
FRAME_NODE_STRIDE = 10
"""A recorded frame of a snow field keeps every 10th node along the track (2 cm, as across): a rut changes over a tyre's
footprint, not over millimetres; across the lane it keeps every strip (ruts have edges there)."""


FRAME_NODES = slice(None, None, FRAME_NODE_STRIDE)


def _frame_level_m(field: SnowField) -> np.ndarray:
    return field.initial_level_m[:, FRAME_NODES] - field.sinkage_m[:, FRAME_NODES]


def _field_frames(field: SnowField, time_s: list[float], level_m: list[np.ndarray]) -> SnowFieldFrames:
    grid = field.x_m[FRAME_NODES], field.y_m, field.ground_m[:, FRAME_NODES], field.initial_level_m[:, FRAME_NODES]
    return SnowFieldFrames(*grid, time_s, np.stack(level_m))


def _result_block(run, scenario, model, ground_contact, setup, rows, stopped_at_m, first_step) -> Result:
    """The ``Result`` of a block of recorded rows (states, sensors, contact outputs), checked physical."""
    mj_model, prefixes = run.mj_model, run.wheel_prefixes
    time_s, qpos, qvel, sensors = rows["time"], rows["qpos"], rows["qvel"], rows["sensors"]
    outputs = {name: values[:, run.row_wheels] for name, values in rows["outputs"].items()}  # model wheel order
    _check_finite(time_s, sensors, first_step)

    def sensor(name: str, axis: int) -> np.ndarray:
        return sensors[:, mj_model.sensor(name).adr[0] + axis]

    gravity = -mj_model.opt.gravity[2]
    wheel_x = np.column_stack([sensor(f"{p}wheel_pos", 0) for p in prefixes])
    wheel_z = np.column_stack([sensor(f"{p}wheel_pos", 2) for p in prefixes])
    accel_cg = sensor("chassis_acc", 2) - gravity
    wheel_accel = np.column_stack([sensor(f"{p}wheel_acc", 2) for p in prefixes]) - gravity
    check_physical(
        time_s,
        {
            "normal_force_n": outputs["normal_force_n"],
            "sinkage_m": outputs["sinkage_m"],
            "qpos": qpos,
            "body_accel_mps2": accel_cg,
            "wheel_accel_mps2": wheel_accel,
        },
        max(float(c.track.max_sinkage_m.max()) for c in run.contacts),  # the deepest z_w on the sampled tracks
        scenario.unilateral or ground_contact == "native",
        first_step,
    )
    body = {"body_z_m": qpos[:, mj_model.joint("heave").qposadr[0]] + mj_model.body("chassis").pos[2]}
    if model == "quarter-mujoco":
        body["body_accel_mps2"] = accel_cg
    else:
        body["pitch_rad"] = qpos[:, mj_model.joint("pitch").qposadr[0]]
        if model == "full-mujoco":
            body["roll_rad"] = qpos[:, mj_model.joint("roll").qposadr[0]]
            body["cab_accel_mps2"] = sensor("cab_acc", 2) - gravity
        body["body_accel_cg_mps2"] = accel_cg
        body["body_accel_seat_mps2"] = sensor("seat_acc", 2) - gravity
    body["speed_mps"] = qvel[:, mj_model.joint("travel").dofadr[0]]
    wheels = {}
    for contact, (_, track_wheels) in zip(run.contacts, run.tracks, strict=True):
        ground = contact.scenario.ground.elevation_m(wheel_x[:, track_wheels])
        surface = contact.surface_m(wheel_x[:, track_wheels]) - outputs["sinkage_m"][:, track_wheels]
        for index, i in enumerate(track_wheels):
            wheels[i] = {
                "x_m": wheel_x[:, i],
                "ground_m": ground[:, index],
                "surface_m": surface[:, index],
                "normal_force_n": outputs["normal_force_n"][:, i],
                "sinkage_m": outputs["sinkage_m"][:, i],
                "wheel_z_m": wheel_z[:, i],
                "wheel_accel_mps2": wheel_accel[:, i],
                "longitudinal_force_n": outputs["longitudinal_force_n"][:, i],
                "motion_resistance_n": outputs["motion_resistance_n"][:, i],
                "drive_torque_nm": outputs["traction_n"][:, i] * contact.rolling_radius_m,
            }
    named = {wheel_name(prefix): wheels[i] for i, prefix in enumerate(prefixes)}
    return Result(model, time_s, wheel_x[:, 0], named, body, scenario, stopped_at_m, setup)


def wheel_name(prefix: str) -> str:
    """The result's name of the wheel whose MJCF names start with ``prefix`` (``front`` for the quarter-car)."""
    return prefix.removesuffix("_") or "front"


OUTPUTS = ("normal_force_n", "sinkage_m", "longitudinal_force_n", "motion_resistance_n", "traction_n")
"""Per-wheel outputs of the contact a run records at every step (``WheelForces`` attributes)."""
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
        moving = previous is not None and previous[0][0][0] > contacts[0].move_at_m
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
            x = contacts[0].wheel_positions(data)[0]
            outputs = dict.fromkeys(OUTPUTS, 0.0) | {
                "normal_force_n": _native_normal_forces(mj_model, data, contacts[0].wheel_body_ids)
            }
            tracks = [(x, None)]
        else:
            mujoco.mj_kinematics(mj_model, data)
            tracks = []
            for track, contact in enumerate(contacts):
                x, z = contact.wheel_positions(data)
                forces = contact.evaluate(x, z, contact.belly_point(data))
                if previous is not None:
                    contact.commit(previous[track][0], x, previous[track][1], forces)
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
    floats[native_law.F_END], floats[native_law.F_MOVE_AT] = run.end_m, contacts[0].move_at_m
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
            floats[native_law.F_MOVE_AT] = contacts[0].move_at_m
            status = native_law.RUNNING
            continue
        yield rows, count, status != native_law.RUNNING, status == native_law.STUCK


def _check_finite(time_s: np.ndarray, sensors: np.ndarray, first_step: int = 0) -> None:
    bad = ~np.all(np.isfinite(sensors), axis=1)
    if np.any(bad):
        step = int(np.argmax(bad))
        raise SimulationDiverged(float(time_s[step]), first_step + step, "MuJoCo sensor data", float("nan"))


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


def _static_height_m(contact: WongContact, wheel_x_m: np.ndarray, wheel: int, load_n: float) -> float:
    """Height of one wheel's centre standing at rest under ``load_n`` (the others off the ground), m.

    Root finding (``brentq``) on the vertical ground force: the radial tyre's
    statics have no closed form.
    """
    clear = contact.surface_m(wheel_x_m) + contact.tire.radius_m + 1.0

    def excess(z_m: float) -> float:
        z = clear.copy()
        z[wheel] = z_m
        return float(contact.evaluate(wheel_x_m, z).fz_n[wheel]) - load_n

    top = float(clear[wheel]) - 1.0
    deepest = top - contact.tire.radius_m / 2 - float(np.max(contact.track.max_sinkage_m))
    return brentq(excess, deepest, top, xtol=1e-12)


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
        for index, wheel in enumerate(wheels):
            corner, x = corners[wheel], offsets[index : index + 1]
            if contact.tire.ray_count == 1:  # one ray on the level start: the report's closed form (eq. 3)
                law = contact.scenario.snow_law_at(float(x[0]))  # its own track's snow
                overlap = static_overlap_m(law, corner, float(contact.rut_m(x)[0]))
                centre_z[wheel] = float(contact.surface_m(x)[0]) + corner.tire_radius_m - overlap
            else:
                centre_z[wheel] = _static_height_m(contact, offsets, index, corner.static_load_n)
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
