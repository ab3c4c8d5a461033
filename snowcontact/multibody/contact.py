"""The snow contact of one wheel track: its window on the terrain, its ruts, and the forces on its wheels.

``WongContact`` is what a MuJoCo model's wheels on one track meet: it asks its ``TrackWindow`` (the terrain
sampled along the track) and its ``TrackRuts`` (the snow's memory under the track) and gives the ground's forces
on the wheel centres (``evaluate``, pure: a function of the wheels' positions and the ruts); ``callback`` is its
MuJoCo side, the reference of the snow contact plugin (``multibody.plugin``). It reads, but never writes, the ruts:
MuJoCo calls it inside every ``mj_forward`` and at each RK4 stage; the step loop commits them once per step
(``TrackRuts.commit``). The radial tyre's stages take the full evaluation at the step's start moved by its
Jacobian (``stage_forces``): the only state the callback keeps, its base, which the step loop sets
(``step_end_forces``, which lets a base that predicted well serve two steps).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from snowcontact.multibody.track import TrackWindow
from snowcontact.params import (
    BELLY_LENGTH_M,
    BELLY_MAX_PRESSURE_PER_STRENGTH,
    BELLY_WIDTH_M,
    TRAILING_RESISTANCE_COEFFICIENTS,
)
from snowcontact.scenario import Scenario
from snowcontact.snow import (
    RutMemory,
    bulldozing_resistance_n,
    compaction_resistance_n,
    compaction_work_j_per_m2,
    footprint_mean_m,
    law_depth_m,
    trailing_resistance_n,
)
from snowcontact.tire import (
    MIN_RAY_INCIDENCE,
    RayMotion,
    VehicleSetup,
    point_tire,
    radial_tire,
    ray_forces,
    rolling_resistance_n,
    tire_static_deflection_m,
    traction_limit_n,
)

STRIP_LOOKAHEAD_NODES = 2
"""Where a tyre reads the snow field's strips to compact them each from its own level: this many rut nodes
(2 mm each) past the one at or behind its centre (the radial tyre's leading loaded column), nodes it has not
pressed (``strips_compaction_work_j_per_m2``; the plugin's SW_STRIP_LOOKAHEAD_NODES)."""
LINEAR_STAGES = 4
"""Evaluations of the contact a base serves per step it spans: the stages of one RK4 step (``mj_step`` calls the
passive force at each), after which the rays are evaluated in full until the step loop rebases."""
LINEAR_REACH_M = 0.05
"""Farthest a wheel may stand from the base for its forces to be linearised about it, m: beyond the stages of any
step (``scenario.MAX_TRAVEL_PER_STEP_M``), so that an ``mj_forward`` elsewhere evaluates the rays anew."""
LINEAR_SPAN_STEPS = 2
"""Steps a base may serve (``step_end_forces``): the stages of the step it began and of the next, where the last
base's prediction fitted."""
LINEAR_SPAN_TOLERANCE = 3e-5
"""How close a base's linearised vertical force must come to the full evaluation at the end of a two-step span
(a quarter of it after one step: the error grows as the span's square) for the next base to span two steps, of
each wheel's force plus ``LINEAR_SPAN_FORCE_FLOOR_N``. Chosen (an assumption of ours, measured on the half car
with the defaults over bumps 1-3) so that the peak normal forces stay within 0.011 % of the tyre evaluated at
every stage under 14.5 cm of snow, 0.021 % at 8-40 km/h in 14.5-30 cm (the issue's bound: 0.1 %; two-step spans
without the check leave 0.1 % on bump 1), and the normal-force history within 0.5 % of its range, while 37-43 %
of the steps end without a full evaluation (at most half can)."""
LINEAR_SPAN_FORCE_FLOOR_N = 1000.0
"""Added to a wheel's vertical force in that comparison, N: a wheel leaving the ground (force near zero) is judged
by a twentieth of its static load, not by its own vanishing force."""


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
        ray_fx_n: the radial tyre's rays' resultant along x (``fx_n`` less traction and resistance), N, or None.
        ray_jacobian: d(ray_fx_n, fz_n)/d(wheel x, wheel z) of the radial tyre, shape (..., wheels, 2, 2), N/m,
            or None.
        contact_area_m2: the radial tyre's loaded columns' area, m^2, or None.
        belly_load_n, belly_drag_n: each wheel's share of the snow's support of the belly and of its drag, N (0
            without a belly): the belly's forces act at the wheel centres, through which the body rests on them
            (assumption: the statics are exact, the body's bounce on its belly is not resolved); the support is
            added to ``fz_n`` where it is applied, the drag is part of ``motion_resistance_n``.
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
    ray_fx_n: np.ndarray | None = None
    ray_jacobian: np.ndarray | None = None
    contact_area_m2: np.ndarray | None = None
    belly_load_n: np.ndarray | None = None
    belly_drag_n: np.ndarray | None = None

    @property
    def longitudinal_force_n(self) -> np.ndarray:
        return self.fx_n

    @property
    def vertical_force_n(self) -> np.ndarray:
        """The ground's vertical force on the wheel centre, N (``fz_n``: what a wheel-force transducer reads)."""
        return self.fz_n


class TrackRuts:
    """The snow's memory under one wheel track: the rut the track leaves and the ruts each of its wheels meets.

    Args:
        rut: plastic rut memory of the track, shared by its wheels, or None (elastic snow).
        wheels: how many wheels run on the track, front to rear.
        windowed: the rut is this run's own and holds the track window's nodes only (``RutMemory.advance``).

    Attributes:
        met_ruts: what each wheel meets: the rut before this run and the presses of the wheels ahead of it, not
            its own (a point tyre's compaction resistance is the snow it compacts anew); on a snow field the mean of
            the strips under the footprint, which its sinkage meets (the point tyre's compaction reads the strips
            themselves: ``strips_compaction_work_j_per_m2``); None on elastic snow.
        field_strips: on a snow field, the strips under the wheels' footprint, which they press (``press``).
        field_caps_m: on a snow field, those strips' z_w per node, (strips, nodes), the deepest each can be
            pressed, m.
    """

    def __init__(self, rut: RutMemory | None, wheels: int, windowed: bool = False) -> None:
        self.rut = rut
        self.windowed = windowed
        self.met_ruts = None if rut is None else [rut.copy() for _ in range(wheels)]
        self.field_strips: list[RutMemory] = []
        self.field_caps_m: np.ndarray | None = None

    def rut_m(self, x_m: np.ndarray, rut: RutMemory | None = None) -> np.ndarray:
        """Depth of the rut (the track's, or ``rut``) at ``x_m``: 0 on elastic snow, m."""
        rut = self.rut if rut is None else rut
        if rut is None:
            return np.zeros_like(x_m)
        return rut.sinkage_at_m(x_m)

    def rut_gradient(self, x_m: np.ndarray) -> np.ndarray:
        """d/dx of the track's rut at ``x_m`` (``rut_m``): 0 on elastic snow."""
        return np.zeros_like(x_m) if self.rut is None else self.rut.gradient_at_m(x_m)

    def advance(self, x_m: float) -> None:
        """A windowed rut drops its nodes behind ``x_m``, as the track window does."""
        if self.windowed:
            for rut in (self.rut, *self.met_ruts):
                rut.advance(x_m)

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

    def _lookahead_node(self, x_m, layout: RutMemory) -> np.ndarray:
        node = np.floor((x_m - layout.start_m) / layout.spacing_m).astype(np.int64)
        return np.clip(node + STRIP_LOOKAHEAD_NODES - layout.first_node, 0, layout.sinkage_nodes_m.size - 1)

    def rut_ahead_m(self, x_m) -> np.ndarray:
        """The track's rut as a snow field's strips are read (``strips_compaction_work_j_per_m2``): at the
        second node ahead of x, pressed by the wheels ahead and by this wheel where it passed already, m."""
        return self.rut.sinkage_nodes_m[self._lookahead_node(x_m, self.rut)]

    def strips_compaction_work_j_per_m2(self, x_m, sinkage_m, strength_pa) -> np.ndarray:
        """On a snow field: the work of compacting each strip under the footprint from its own rut to ``sinkage_m``
        (at most to its own z_w, as the strips are pressed), averaged over the strips, J/m^2 (a strip pressed deeper
        gives none). Each strip is read at the second node ahead of x (``STRIP_LOOKAHEAD_NODES``), which the tyre
        has not pressed yet when x is where it presses now (the point tyre's centre, the radial tyre's leading
        loaded column): it presses the nodes it passed, and its run-in's rut ends at x = 0, where a pitched
        body's front wheel may stand a fraction of a millimetre behind. (A wheel rolling back by more than that,
        a stuck vehicle rocking, reads its own rut there and compacts nothing.)"""
        node = self._lookahead_node(x_m, self.field_strips[0])
        total = np.zeros(np.shape(sinkage_m))
        for strip, caps in zip(self.field_strips, self.field_caps_m, strict=True):  # strip after strip, as the plugin
            cap = caps[node]
            pressed = compaction_work_j_per_m2(np.minimum(sinkage_m, cap), cap, strength_pa)
            already = compaction_work_j_per_m2(strip.sinkage_nodes_m[node], cap, strength_pa)
            total = total + np.maximum(pressed - already, 0.0)
        return total / len(self.field_strips)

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


class WongContact:
    """Snow contact of one wheel track's wheels: the terrain window, the ruts, the tyre and the drive's command.

    Args:
        scenario: the track's one-track scenario (``Scenario.on_side``, ``at_y``): snow law, wheel-following
            profile and contact side.
        setup: tyre model, force direction and drive.
        wheel_body_ids: MuJoCo body id of each wheel, front to rear, shape (n,).
        rut: plastic rut memory shared by the wheels, or None (elastic snow).
        start_m, end_m: track extent the wheels cover, m.
        window_m: length of track held sampled at once, m (None: all of it); ``follow`` moves it on.
        windowed_rut: the rut is this run's own and holds the window's nodes only (``RutMemory.advance``).
        wheels_ahead: wheels that ran along the track before this run's (earlier passes in the same ruts).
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
        wheels_ahead: int = 0,
    ) -> None:
        corner = scenario.corner
        if setup.tire_model == "radial" and setup.ray_count == 1:  # one ray straight down: the point tyre
            setup = dataclasses.replace(setup, tire_model="point", contact_force="vertical")
        self.setup = setup
        self.scenario = scenario
        self.tire_stiffness_n_per_m = corner.tire_stiffness_n_per_m
        self.contact_area_m2 = corner.contact_area_m2
        self.tire_width_m = corner.tire_width_m
        self.unilateral = scenario.unilateral
        self.wheel_body_ids = np.asarray(wheel_body_ids, dtype=int)
        radial = setup.tire_model == "radial"
        self.tire = radial_tire(corner, setup.ray_count, setup.ray_law) if radial else point_tire(corner)
        self.window = TrackWindow(scenario, start_m, end_m, self.tire.radius_m, window_m)
        self.ruts = TrackRuts(rut, len(self.wheel_body_ids), windowed_rut)
        self.scenario_speed_mps = scenario.speed_mps
        self.rolling_radius_m = self.tire.radius_m - tire_static_deflection_m(corner, self.setup)
        """Radius the wheel rolls on at the static load on flat rigid ground, m: drive torque = traction x this."""
        order = wheels_ahead + np.arange(len(self.wheel_body_ids))  # wheels through the snow before each
        coefficients = (0.0, *TRAILING_RESISTANCE_COEFFICIENTS)
        self.trailing_coefficient = np.array([coefficients[k] if k < len(coefficients) else 0.0 for k in order])
        """Each wheel's coefficient of its resistance in the rut of the wheels ahead (``trailing_resistance_n``)."""
        self.traction_command_n = np.zeros(len(self.wheel_body_ids))
        """Tractive force each wheel's drive asks for, N: an input set by the run loop before each step."""
        self.belly_width_m = BELLY_WIDTH_M * len(self.wheel_body_ids) / 4
        """The model's share of the belly's width (a quarter per corner), m."""
        self.belly_area_m2 = self.belly_width_m * BELLY_LENGTH_M
        """The model's share of the belly's area that rests on the snow, m^2."""
        self.linear_stages = True
        """The radial tyre's stages are linearised about the step's start (``stage_forces``); False: each stage
        is evaluated in full."""
        self.stage_base: tuple[np.ndarray, np.ndarray, WheelForces, np.ndarray] | None = None
        """(wheel x, wheel z, full evaluation, where its compaction was read) the stages linearise about
        (``rebase``)."""
        self.stage_base_uses = 0
        """The stages linearised about it so far."""
        self.stage_base_span = 1
        """The steps whose stages it serves: 1, or ``LINEAR_SPAN_STEPS`` once extended (``step_end_forces``)."""
        self.span_fits = False
        """The last base's prediction at the step end that replaced it was within ``LINEAR_SPAN_TOLERANCE``."""
        self.belly_body_id: int | None = None
        self.belly_offset_m = np.zeros(3)
        """The belly point in the body frame: under its middle at the static clearance, m (set by ``prepare_run``)."""

    def follow(self, rear_x_m: float) -> None:
        """Move the track window (and a windowed rut) on behind the rear wheel (``TrackWindow.advance``)."""
        if self.window.advance(rear_x_m):
            self.ruts.advance(float(self.window.surface_x_m[0]))

    def belly_forces_n(self, belly_x_m, belly_z_m) -> tuple[np.ndarray, np.ndarray]:
        """(support, drag) of the snow on the belly at (x, z), N, from the virgin snow between the tracks that
        rises above it.

        - Support: the Wong pressure of the snow pressed by the belly's penetration, over ``belly_area_m2``. The
          pressure at the belly's middle acts over its whole area (assumption: the belly's pitch, which tilts it
          by a few cm along its length, is not resolved), and the snow under it is pressed by its penetration at
          each instant (as the belly moves on, its front meets virgin snow and its rear stands on what the front
          compacted to about the same level). Held at ``BELLY_MAX_PRESSURE_PER_STRENGTH`` P_w.
        - Drag: Bekker compaction, at most down to z_w, by a plate of ``belly_width_m``, and beyond z_w (the snow
          its compaction cannot absorb) the bulldozing of the rest (``snow.bulldozing_resistance_n``).

        The run is flagged high-centred once the belly meets the snow.
        """
        penetration = np.maximum(self.window.sample(belly_x_m, self.window.snow_top_m) - belly_z_m, 0.0)
        max_sinkage = self.window.sample(belly_x_m, self.window.track.max_sinkage_m)
        strength = self.window.sample(belly_x_m, self.window.strength_pa)
        held = BELLY_MAX_PRESSURE_PER_STRENGTH * strength
        compacted = np.divide(penetration, max_sinkage, out=np.zeros_like(penetration), where=max_sinkage > 0.0)
        with np.errstate(divide="ignore"):
            pressure = np.where(compacted < 1.0, -strength * np.log1p(-np.minimum(compacted, 1.0)), held)
        work = compaction_work_j_per_m2(np.minimum(penetration, max_sinkage), max_sinkage, strength)
        pushed = bulldozing_resistance_n(
            self.belly_width_m, strength, np.where(max_sinkage > 0.0, penetration - max_sinkage, 0.0)
        )
        return self.belly_area_m2 * np.minimum(pressure, held), self.belly_width_m * work + pushed

    def belly_point(self, data: mujoco.MjData) -> tuple[float, float] | None:
        """World (x, z) of the belly, m; None when the model has no body set (``prepare_run`` sets it)."""
        if self.belly_body_id is None:
            return None
        point = data.xpos[self.belly_body_id] + data.xmat[self.belly_body_id].reshape(3, 3) @ self.belly_offset_m
        return float(point[0]), float(point[2])

    def inputs_digest(self) -> bytes:
        """A digest of everything ``evaluate`` reads for the vertical force and the rays' Jacobian (without a
        belly): the window's samples, the track's rut and a snow field's strips, the tyre, the setup and the
        contact's constants. Contacts of equal digests give equal ``fz_n``, ``ray_jacobian`` and ``sinkage_m`` at
        equal wheel positions, bit for bit (what ``prepare``'s statics rely on to reuse a solve); not the resistance and
        traction, which read the met ruts, the trailing coefficients and the drive's command too."""
        window, tire, rut = self.window, self.tire, self.ruts.rut
        scalars = (self.setup, tire.radius_m, tire.law, self.tire_stiffness_n_per_m, self.contact_area_m2)
        scalars += (self.tire_width_m, self.unilateral)
        arrays = [window.surface_x_m, window.virgin_surface_m, window.surface_slope, window.strength_pa]
        arrays += [window.snow_top_m, *(getattr(window.track, f.name) for f in dataclasses.fields(window.track))]
        arrays += [tire.angle_rad, tire.stiffness_n_per_m, tire.column_area_m2]
        for nodes in (rut, *self.ruts.field_strips) if rut is not None else ():
            scalars += (nodes.start_m, nodes.spacing_m, nodes.first_node)
            arrays.append(nodes.sinkage_nodes_m)
        digest = hashlib.blake2b(repr(scalars).encode(), digest_size=32)
        for values in arrays:
            digest.update(np.int64(values.size).tobytes())  # each array's length: no two splits hash alike
            digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
        return digest.digest()

    def evaluate(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly=None) -> WheelForces:
        """The ground's forces on wheel centres at (x, z), shape (..., wheels), and on the belly at ``belly``
        ((x, z), driven runs): pure. For the radial tyre also the rays' resultant and its Jacobian."""
        wheel_x_m, wheel_z_m = np.asarray(wheel_x_m, dtype=float), np.asarray(wheel_z_m, dtype=float)
        if self.setup.tire_model == "radial":
            return self._radial(wheel_x_m, wheel_z_m, belly)
        tire, setup = self.tire, self.setup
        overlap = self.window.surface_m(wheel_x_m) - (wheel_z_m - tire.radius_m)
        if setup.contact_force == "normal":
            angle = np.arctan(self.window.sample(wheel_x_m, self.window.surface_slope))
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
            self.window.snow(wheel_x_m),
            self.ruts.rut_m(wheel_x_m),
            self.tire_stiffness_n_per_m,
            self.contact_area_m2,
            self.unilateral,
        )
        area = np.where(rays.fz_n > 0.0, self.contact_area_m2, 0.0)
        return self._wheel_forces(
            wheel_x_m, wheel_z_m, rays.fx_n, rays.fz_n, rays.normal_force_n, rays.sinkage_m, area, belly
        )

    def _radial(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly) -> WheelForces:
        tire, window = self.tire, self.window
        sin_angle, cos_angle = np.sin(tire.angle_rad), np.cos(tire.angle_rad)
        tip_x = wheel_x_m[..., None] + tire.radius_m * sin_angle
        overlap = window.surface_m(tip_x) - (wheel_z_m[..., None] - tire.radius_m * cos_angle)
        slope = window.sample(tip_x, window.surface_slope)
        incidence = np.maximum(cos_angle + slope * sin_angle, MIN_RAY_INCIDENCE)
        # A ray presses the snow under its end: its tip moved back along it by the least shortening the snow
        # allows, the overlap a column compacted through z_w leaves (on rigid ground the whole overlap, the point
        # where it meets the surface). Not by the whole overlap in snow: a buried tyre's rays reach the surface
        # beyond its centre, and its rear rays would press the virgin snow ahead of it.
        tip_max_sinkage = window.sample(tip_x, window.track.max_sinkage_m)
        pressed = np.maximum(overlap - tip_max_sinkage, 0.0)
        column_x = tip_x - pressed / incidence * sin_angle
        snow, rut = window.snow(column_x), self.ruts.rut_m(column_x)
        # The rays' inputs along a motion of the wheel (axis 0: along x, along z): the tip's overlap and slope,
        # the column's position, and the snow and the rut at the column (their segments' gradients).
        along_x = np.array([1.0, 0.0]).reshape((2,) + (1,) * tip_x.ndim)
        d_overlap = window.gradient(tip_x, window.virgin_surface_m) * along_x - (1.0 - along_x)
        d_slope = window.gradient(tip_x, window.surface_slope) * along_x
        d_incidence = np.where(cos_angle + slope * sin_angle > MIN_RAY_INCIDENCE, d_slope * sin_angle, 0.0)
        d_tip_max_sinkage = window.gradient(tip_x, window.track.max_sinkage_m) * along_x
        d_pressed = np.where(overlap > tip_max_sinkage, d_overlap - d_tip_max_sinkage, 0.0)
        d_column_x = along_x - sin_angle * (d_pressed - pressed * d_incidence / incidence) / incidence
        # On a snow field the square-root rays' columns press each strip under the footprint from its own level.
        strips = self.ruts.field_strips if tire.law == "square-root" else []
        strip_levels = np.stack([strip.sinkage_at_m(column_x) for strip in strips]) if strips else None
        motion = RayMotion(
            d_overlap,
            d_incidence,
            tuple(window.gradient(column_x, values) * d_column_x for values in window.snow_constants),
            self.ruts.rut_gradient(column_x) * d_column_x,
            np.stack([strip.gradient_at_m(column_x) * d_column_x for strip in strips], axis=1) if strips else None,
        )
        law = (tire.stiffness_n_per_m, tire.column_area_m2)
        constants = (self.tire_stiffness_n_per_m, self.contact_area_m2, self.unilateral)
        rays = ray_forces(
            overlap, cos_angle, sin_angle, slope, *law, snow, rut, *constants, motion, tire.law, strip_levels
        )
        ray_fx, fz = rays.fx_n.sum(axis=-1), rays.fz_n.sum(axis=-1)
        in_contact = rays.fz_n > 0.0
        # The deepest loaded column; a wheel in the air stands over the rut under its centre.
        loaded_sinkage = np.where(in_contact, rays.sinkage_m, -np.inf).max(axis=-1)
        sinkage = np.where(np.isfinite(loaded_sinkage), loaded_sinkage, self.ruts.rut_m(wheel_x_m))
        area = np.sum(in_contact * tire.column_area_m2, axis=-1)
        d_fz = rays.d_fz_n
        d_fx = -d_fz / cos_angle * sin_angle
        jacobian = np.stack([d_fx.sum(axis=-1), d_fz.sum(axis=-1)], axis=0)  # (force, motion, ..., wheels)
        return self._wheel_forces(
            wheel_x_m,
            wheel_z_m,
            ray_fx,
            fz,
            np.hypot(ray_fx, fz),
            sinkage,
            area,
            belly,
            column_x_m=column_x,
            column_sinkage_m=np.where(in_contact, rays.sinkage_m, np.nan),
            ray_force_n=rays.normal_force_n,
            ray_fx_n=ray_fx,
            ray_jacobian=np.moveaxis(jacobian, (0, 1), (-2, -1)),
            contact_area_m2=area,
        )

    @staticmethod
    def _read_x_m(wheel_x_m, column_x_m, column_sinkage_m) -> np.ndarray:
        """Where a tyre's compaction resistance is read: the radial tyre's leading loaded column, else (the
        point tyre, a wheel in the air) its centre, m."""
        if column_x_m is None:
            return wheel_x_m
        leading = np.where(np.isfinite(column_sinkage_m), column_x_m, -np.inf).max(axis=-1)
        return np.where(np.isfinite(leading), leading, wheel_x_m)

    def _wheel_forces(
        self, wheel_x_m, wheel_z_m, ray_fx, fz, normal, sinkage, area, belly, read_x_m=None, **columns
    ) -> WheelForces:
        """The forces on the wheels from their tyres' reaction (ray_fx, fz; normal, sinkage and loaded area):
        resistance, and with the torque drive traction, applied along the track.

        On plastic snow a tyre buried past its centre bulldozes (``snow.bulldozing_resistance_n``) the snow a tyre
        radius ahead that lies between its centre and its top, over the ruts the wheel meets and above the ground:
        no ray of its lower half presses that snow down, its upper arc pushes it ahead (assumptions: the snow
        below the centre is compacted, as Wong's law has it, and none of it is pushed; the compaction still counts
        the top layer that is pushed instead, some 7 % of the bulldozing at 1.15 m of snow)."""
        setup = self.setup
        max_sinkage = self.window.sample(wheel_x_m, self.window.track.max_sinkage_m)
        # What the radial tyre's rays do not push back: the tyre's rolling and the rut's resistance.
        not_by_rays = resistance = rolling_resistance_n(normal)
        if self.ruts.rut is not None:
            met = self._met_m(wheel_x_m)
            strength = self.window.sample(wheel_x_m, self.window.strength_pa)
            trailing = trailing_resistance_n(
                self.trailing_coefficient, fz, met, max_sinkage, strength, self.scenario.snow_law.final_density_gcc
            )
            not_by_rays = not_by_rays + trailing
            # Read ahead of where the tyre presses: its centre, or the radial tyre's leading loaded column (where
            # linearised, the base's moved with the wheel: ``read_x_m``).
            read_x = read_x_m
            if read_x is None:
                read_x = self._read_x_m(wheel_x_m, columns.get("column_x_m"), columns.get("column_sinkage_m"))
            if self.ruts.field_strips and (setup.tire_model == "point" or self.tire.law == "square-root"):
                # Each strip from its own level.
                work = self.ruts.strips_compaction_work_j_per_m2(read_x, sinkage, strength)
                compaction = self.tire_width_m * work
            else:
                # From the rut met; the square-root rays, whose leading column may fall back over snow the wheel
                # pressed already (climbing a bump's face), from the track's rut there, as the strips are read:
                # a run on a lane field (what a recording shows) records the resistance its ruts would.
                from_m = met
                if setup.tire_model == "radial" and self.tire.law == "square-root":
                    from_m = self.ruts.rut_ahead_m(read_x)
                compaction = compaction_resistance_n(self.tire_width_m, sinkage, from_m, max_sinkage, strength)
            ahead_x = wheel_x_m + self.tire.radius_m
            met_ahead = self._met_m(ahead_x)
            ahead_max_sinkage = self.window.sample(ahead_x, self.window.track.max_sinkage_m)
            ahead_strength = self.window.sample(ahead_x, self.window.strength_pa)
            snow_depth = law_depth_m(ahead_max_sinkage, ahead_strength, self.scenario.snow_law.final_density_gcc)
            centre_depth = self.window.sample(ahead_x, self.window.snow_top_m) - met_ahead - wheel_z_m
            bulldozing = bulldozing_resistance_n(
                self.tire_width_m,
                ahead_strength,
                np.minimum(centre_depth, snow_depth - met_ahead),  # no deeper than the ground
                centre_depth - self.tire.radius_m,  # the tyre's top
            )
            not_by_rays = not_by_rays + bulldozing
            resistance = not_by_rays + compaction
        belly_load = belly_drag = np.zeros_like(fz)
        if setup.drive == "torque":
            limit = traction_limit_n(normal, area, max_sinkage > 0.0)
            traction = np.clip(self.traction_command_n, -limit, limit)
            applied = resistance if setup.tire_model == "point" else not_by_rays
            if belly is not None:  # shared by the wheels, which carry the body
                belly_load, belly_drag = (
                    np.broadcast_to(force / len(self.wheel_body_ids), fz.shape) for force in self.belly_forces_n(*belly)
                )
                resistance, applied = resistance + belly_drag, applied + belly_drag
            fx = ray_fx + traction - applied
        else:
            traction = np.zeros_like(fz)
            fx = ray_fx
        return WheelForces(
            fx, fz, normal, sinkage, resistance, traction, belly_load_n=belly_load, belly_drag_n=belly_drag, **columns
        )

    def _met_m(self, x_m: np.ndarray) -> np.ndarray:
        """The rut each wheel meets (``TrackRuts.met_ruts``) at ``x_m``, shape (..., wheels), m."""
        return np.stack([self.ruts.rut_m(x_m[..., i], rut) for i, rut in enumerate(self.ruts.met_ruts)], axis=-1)

    def rebase(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, forces: WheelForces) -> None:
        """Take a full evaluation (``evaluate``) at the state a step starts from as what its stages linearise
        about (``stage_forces``), as the plugin's ``advance`` does; nothing for the point tyre."""
        if forces.ray_jacobian is not None and self.linear_stages:
            x = np.array(wheel_x_m, dtype=float)
            self.stage_base = (
                x,
                np.array(wheel_z_m, dtype=float),
                forces,
                self._read_x_m(x, forces.column_x_m, forces.column_sinkage_m),
            )
            self.stage_base_uses = 0
            self.stage_base_span = 1

    def step_end_forces(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly=None) -> tuple[WheelForces, bool]:
        """The forces at the state a step reached, as the plugin's ``advance`` finds them, and whether they were
        evaluated in full (then they are the next step's base, and the ruts are pressed from them). A base that
        served one step spans the next too (``LINEAR_SPAN_STEPS``) where the last base's prediction fitted and
        every wheel stands within ``LINEAR_REACH_M`` of it: the forces here are then linearised about it, and
        nothing is pressed until the next full evaluation."""
        base = self.stage_base
        if (
            base is not None
            and self.span_fits
            and self.stage_base_span == 1
            and self.stage_base_uses == LINEAR_STAGES
            and np.all(np.abs(wheel_x_m - base[0]) <= LINEAR_REACH_M)
            and np.all(np.abs(wheel_z_m - base[1]) <= LINEAR_REACH_M)
        ):
            self.stage_base_span = LINEAR_SPAN_STEPS
            return self._linear_forces(wheel_x_m, wheel_z_m, belly), False
        forces = self.evaluate(wheel_x_m, wheel_z_m, belly)
        self.span_fits = self._span_fits(wheel_x_m, wheel_z_m, forces)
        self.rebase(wheel_x_m, wheel_z_m, forces)
        return forces, True

    def _span_fits(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, forces: WheelForces) -> bool:
        """Whether the base, having served its whole span, predicted the full evaluation ``forces`` at the step's
        end to within the span's tolerance (``LINEAR_SPAN_TOLERANCE``)."""
        base = self.stage_base
        if base is None or self.stage_base_uses != LINEAR_STAGES * self.stage_base_span:
            return False
        dx, dz = wheel_x_m - base[0], wheel_z_m - base[1]
        jacobian = base[2].ray_jacobian
        predicted = base[2].fz_n + (jacobian[:, 1, 0] * dx + jacobian[:, 1, 1] * dz)
        span = float(self.stage_base_span)
        tolerance = LINEAR_SPAN_TOLERANCE * (span * span) / float(LINEAR_SPAN_STEPS * LINEAR_SPAN_STEPS)
        error = np.abs(forces.fz_n - predicted) / (np.abs(forces.fz_n) + LINEAR_SPAN_FORCE_FLOOR_N)
        return bool(np.all(error <= tolerance))

    def stage_forces(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly=None) -> WheelForces:
        """The forces at a stage of a step, shape (wheels,). The radial tyre's rays are linearised about the full
        evaluation at the state the step began from (``rebase``) for ``LINEAR_STAGES`` stages a step it spans, while
        every wheel stands within ``LINEAR_REACH_M`` of it: its resultant plus the Jacobian times the wheels'
        displacement, its loaded area and sinkage held. Otherwise a full evaluation; without any base (the
        first step of a loop that does not rebase) that becomes the base, as the first of its stages."""
        base = self.stage_base
        if base is not None and self.stage_base_uses < LINEAR_STAGES * self.stage_base_span:
            dx, dz = wheel_x_m - base[0], wheel_z_m - base[1]
            if np.all(np.abs(dx) <= LINEAR_REACH_M) and np.all(np.abs(dz) <= LINEAR_REACH_M):
                self.stage_base_uses += 1
                return self._linear_forces(wheel_x_m, wheel_z_m, belly)
        forces = self.evaluate(wheel_x_m, wheel_z_m, belly)
        if base is None:
            self.rebase(wheel_x_m, wheel_z_m, forces)
            self.stage_base_uses = 1
        return forces

    def _linear_forces(self, wheel_x_m: np.ndarray, wheel_z_m: np.ndarray, belly=None) -> WheelForces:
        """The forces linearised about the base: its resultant plus the Jacobian times the wheels' displacement,
        its loaded area and sinkage held."""
        base_x, base_z, at_base, base_read_x = self.stage_base
        dx, dz = wheel_x_m - base_x, wheel_z_m - base_z
        jacobian = at_base.ray_jacobian
        ray_fx = at_base.ray_fx_n + (jacobian[:, 0, 0] * dx + jacobian[:, 0, 1] * dz)
        fz = at_base.fz_n + (jacobian[:, 1, 0] * dx + jacobian[:, 1, 1] * dz)
        if self.unilateral:  # the rays push: a resultant that would pull is the tyre leaving the ground
            ray_fx, fz = np.where(fz < 0.0, 0.0, ray_fx), np.maximum(fz, 0.0)
        normal = np.hypot(ray_fx, fz)
        return self._wheel_forces(
            wheel_x_m,
            wheel_z_m,
            ray_fx,
            fz,
            normal,
            at_base.sinkage_m,
            at_base.contact_area_m2,
            belly,
            read_x_m=base_read_x + dx,  # the base's leading column, moved with the wheel
        )

    def wheel_positions(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        centres = data.xpos[self.wheel_body_ids]
        return centres[:, 0].copy(), centres[:, 2].copy()

    def callback(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """mjcb_passive: add each wheel's ground force, applied at its centre, to qfrc_passive."""
        x_m, z_m = self.wheel_positions(data)
        forces = self.stage_forces(x_m, z_m, self.belly_point(data))
        applied_fz = forces.fz_n + forces.belly_load_n
        for body_id, fx, fz in zip(self.wheel_body_ids, forces.fx_n, applied_fz, strict=True):
            mujoco.mj_applyFT(
                model, data, np.array([fx, 0.0, fz]), np.zeros(3), data.xpos[body_id], body_id, data.qfrc_passive
            )
