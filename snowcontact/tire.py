"""The tyre on snow or ground: point and radial-spring tyres, the reaction's direction, traction and resistance.

Pure functions of the state, as ``snow.contact_law``; the MuJoCo glue applies what
they return. Conventions: x forward along the track, z up; a ray leaves the
wheel centre at angle phi from straight down, positive forward, along
e = (sin phi, -cos phi); its force on the wheel acts along -e, through the
wheel centre, so the normal reaction never spins the wheel.

**One ray.** A ray of spring rate k, whose tip lies ``overlap`` below the virgin
snow surface (measured vertically) where that surface has slope s, presses a
vertical snow column of area a. Its tip reaches the compacted surface after a
shortening of (overlap - d) / g along the ray, g = cos phi + s sin phi (the
tangent-plane intersection of the ray with the surface; g = cos phi on level
ground), so its force is k (overlap - d) / g and its vertical share on the
column is k_v (overlap - d), k_v = k cos phi / g. The column obeys the Wong law
(``snow`` module): the same closed form as the point tyre with kappa = k_v / (a P_w).

- The **point** tyre is one ray: straight down (``vertical``, the report's model)
  or along the normal of the wheel-following surface it stands on (``normal``,
  phi = the surface's slope angle, so k_v = k cos^2 phi: a vertical spring on a
  slope overstates the vertical force by 1 / cos^2). Its overlap is measured
  under the wheel centre: exact contact of the round tyre on the ``envelope``
  profile (the locus of its centre); on the ``point`` profile's slopes it
  underestimates the overlap along the normal.
- The **radial** tyre (Davis 1974 and successors: a rigid rim with radial springs
  round its lower arc) has ``RAY_COUNT`` rays over its lower half, each with
  the arc-length share of the footprint as its column (b R dphi cos phi: the ground under
  its arc element, so that the columns tile the footprint), meeting the
  ground itself (its rays envelope obstacles); its ray rate is calibrated
  (``radial_tire``) so that its static vertical stiffness at the static load is
  the report's k_u. With one ray it is the point tyre.

**The ray law.** A linear ray law summed over a circular arc gives a load that grows
as deflection^1.5 (the footprint lengthens as its square root): 22 % stiffer than
k_u at bump 1's peak, 21 % softer at half load. A pneumatic tyre is close to linear.
The radial tyre's default ``square-root`` law, F = k (sqrt(e + c0) - sqrt(c0)) along
the ray for a shortening e, sums to a load proportional to deflection (the integral of
sqrt(d - x^2 / 2R) over the footprint is linear in d) and spreads it over the footprint
as a semi-ellipse, Hertz's line-contact distribution; c0 (``RAY_ONSET_COMPRESSION_M``)
keeps a ray's rate finite where it first touches. On snow the column then obeys
F cos phi = a p(z) with no closed form: the Wong pressure p = P_w ln(z_w / r) of the
depth r left below it, solved for t = ln(r / z_w) (``square_root_ray_law``). The
``linear`` law stays selectable (``VehicleSetup.ray_law``).

**Along the track.** The ground's tractive force on a driven wheel (applied along
the track, horizontally: on a face of slope theta its share along the surface is
cos theta, an approximation) is capped by
traction: Mohr-Coulomb shear of snow, A c + N tan(phi_s) ([W] in ``params``), or
friction on bare ground. The motion resistance is the tyre's rolling resistance
and, for the point tyre on plastic snow, Bekker's compaction resistance (the
radial tyre's front rays produce it themselves: what they compact behind them
stays). Elastic snow (the report's) gives back what it is pressed with: no
compaction resistance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from snowcontact.errors import ParameterError, check_choice, check_positive
from snowcontact.params import (
    BARE_GROUND_FRICTION,
    HMMWV_WHEEL_TORQUE_LIMIT_NM,
    ROLLING_RESISTANCE_COEFFICIENT,
    SNOW_COHESION_PA,
    SNOW_FRICTION_ANGLE_DEG,
)
from snowcontact.snow import equilibrium_depth_m
from snowcontact.vehicles import VehicleCorner

TireModel = Literal["radial", "point"]
TIRE_MODELS: tuple[str, ...] = get_args(TireModel)
RayLaw = Literal["square-root", "linear"]
RAY_LAWS: tuple[str, ...] = get_args(RayLaw)
ContactForce = Literal["normal", "vertical"]
CONTACT_FORCES: tuple[str, ...] = get_args(ContactForce)
Drive = Literal["torque", "constant-speed"]
DRIVES: tuple[str, ...] = get_args(Drive)

RAY_COUNT = 180
"""Rays of the radial tyre: one per degree of the lower half, at the centres of 1-degree sectors."""
MIN_RAY_COUNT = 30
"""Fewest rays of a radial tyre (6 degrees apart): enough for its calibration to have a root."""
RAY_HALF_ANGLE_RAD = math.radians(90.0)
"""The rays cover the whole lower half: a column the rim's arc has not reached yet is met by a ray, not
compacted at once by the arc's edge, so the compaction work is done by the rays' forces for every sinkage
up to the tyre radius (deeper, the tyre buries: ``validity`` says so)."""
MIN_RAY_INCIDENCE = 0.2
"""Smallest g = cos phi + s sin phi accepted: a ray nearly parallel to the surface is held at this
incidence (it then barely touches: its overlap is small)."""
RAY_ONSET_COMPRESSION_M = 0.5e-3
"""c0 of the square-root ray law, m (numerics): a ray's rate k / (2 sqrt(e + c0)) stays finite as it touches;
a fortieth of the static deflection: the tyre's stiffness stays within 4 % of k_u from half to twice the static load
(``test_tire_drive``)."""
STIFFNESS_STEP_M = 2e-3
"""Half-width of the central difference that measures the radial tyre's static stiffness, m: a few ray
entries wide, so that the stiffness does not step with each ray that touches."""


@dataclass(frozen=True)
class VehicleSetup:
    """How a MuJoCo vehicle meets the ground and moves along it.

    Attributes:
        tire_model: ``radial`` (default: radial springs round the lower arc) or
            ``point`` (the report's one-point tyre).
        contact_force: ``normal`` (default: the reaction along the surface
            normal, for the point tyre) or ``vertical`` (the report's). The radial
            tyre's rays set their own directions.
        drive: ``torque`` (default: wheel torques from a speed controller, the
            body free to slow down) or ``constant-speed`` (the report's: an
            infinitely heavy carriage keeps the speed).
        wheel_torque_limit_nm: largest drive torque per wheel, N m.
        ray_count: rays of the radial tyre (1 is the point tyre, straight down).
        cab_mounts: the full car's cab rides on its four body mounts (default); False: it is rigid on the frame.
        ray_law: the radial tyre's ray law: ``square-root`` (default: its load grows in proportion to its
            deflection, as a pneumatic tyre's) or ``linear`` (load ~ deflection^1.5).
    """

    tire_model: TireModel = "radial"
    contact_force: ContactForce = "normal"
    drive: Drive = "torque"
    wheel_torque_limit_nm: float = HMMWV_WHEEL_TORQUE_LIMIT_NM
    ray_count: int = RAY_COUNT
    cab_mounts: bool = True
    ray_law: RayLaw = "square-root"

    def __post_init__(self) -> None:
        check_choice("tire_model", self.tire_model, TIRE_MODELS)
        check_choice("ray_law", self.ray_law, RAY_LAWS)
        check_choice("contact_force", self.contact_force, CONTACT_FORCES)
        check_choice("drive", self.drive, DRIVES)
        check_positive("wheel_torque_limit_nm", self.wheel_torque_limit_nm)
        if not isinstance(self.cab_mounts, bool):  # "off" would read as true
            raise ParameterError("cab_mounts", self.cab_mounts, "True (the cab on its mounts) or False (rigid)")
        if (
            isinstance(self.ray_count, bool)
            or not isinstance(self.ray_count, int)
            or not (self.ray_count == 1 or self.ray_count >= MIN_RAY_COUNT)
        ):
            raise ParameterError("ray_count", self.ray_count, f"1 (the point tyre) or an integer >= {MIN_RAY_COUNT}")

    @classmethod
    def as_in_report(cls) -> VehicleSetup:
        """The report's assumptions: one-point tyre, vertical force, constant speed."""
        return cls("point", "vertical", "constant-speed")

    @property
    def is_report(self) -> bool:
        return (self.tire_model, self.contact_force, self.drive) == ("point", "vertical", "constant-speed")


@dataclass(frozen=True)
class RayTire:
    """A tyre as rays from its centre, each of shape (n,).

    Attributes:
        angle_rad: ray angles from straight down, positive forward, rad.
        stiffness_n_per_m: spring rate of each ray along it, N/m (of the ``square-root`` law: its k, N/m^0.5).
        column_area_m2: area of the snow column each ray presses, m^2.
        radius_m: unloaded radius, m.
        law: ``linear`` or ``square-root`` (module docstring).
    """

    angle_rad: np.ndarray
    stiffness_n_per_m: np.ndarray
    column_area_m2: np.ndarray
    radius_m: float
    law: RayLaw = "linear"

    @property
    def ray_count(self) -> int:
        return self.angle_rad.size


def point_tire(corner: VehicleCorner) -> RayTire:
    """The report's tyre: one vertical ray of rate k_u on the contact area A_c."""
    return RayTire(
        np.zeros(1), np.full(1, corner.tire_stiffness_n_per_m), np.full(1, corner.contact_area_m2), corner.tire_radius_m
    )


@functools.lru_cache(maxsize=64)
def radial_tire(
    corner: VehicleCorner,
    ray_count: int = RAY_COUNT,
    law: RayLaw = "square-root",
    half_angle_rad: float = RAY_HALF_ANGLE_RAD,
):
    """The radial-spring tyre whose static vertical stiffness on flat rigid ground at the static load is k_u.

    The ray rate is found by root finding (``brentq``) on the central-difference
    stiffness at the static load; ``static_stiffness_n_per_m`` measures it again. Kept per corner (a sweep's
    crossings share it: the root finding cost 24 ms each), its arrays read-only.
    """
    check_choice("ray_law", law, RAY_LAWS)
    if ray_count == 1:
        return point_tire(corner)
    sector_rad = 2 * half_angle_rad / ray_count
    angles = -half_angle_rad + sector_rad * (np.arange(ray_count) + 0.5)
    # The ray's column is the ground under its arc element: b R dphi projected, cos phi.
    area = corner.tire_width_m * corner.tire_radius_m * sector_rad * np.cos(angles)

    def tire(rate_n_per_m: float) -> RayTire:
        return RayTire(angles, np.full(ray_count, rate_n_per_m), area, corner.tire_radius_m, law)

    for shared in (angles, area):
        shared.setflags(write=False)

    def excess(rate_n_per_m: float) -> float:
        return static_stiffness_n_per_m(tire(rate_n_per_m), corner.static_load_n) - corner.tire_stiffness_n_per_m

    from scipy.optimize import brentq  # here: the import costs a tenth of a second

    # About the rate at which the tyre carries the static load at the point tyre's deflection; a linear law's
    # softer start (deflection^1.5) calls for less, within the bracket.
    guess = corner.static_load_n / flat_load_n(tire(1.0), corner.static_tire_deflection_m)
    rate = brentq(excess, guess / 4, guess * 4, xtol=1e-9 * guess)
    calibrated = tire(rate)
    calibrated.stiffness_n_per_m.setflags(write=False)
    return calibrated


@functools.lru_cache(maxsize=64)
def tire_static_deflection_m(corner: VehicleCorner, setup: VehicleSetup | None) -> float:
    """Static deflection on flat rigid ground of the tyre a run uses (the point tyre's without a setup), m (kept:
    a run reads it several times, a sweep's crossings share it)."""
    if setup is None or setup.tire_model == "point" or setup.ray_count == 1:
        return corner.static_tire_deflection_m
    return static_deflection_m(radial_tire(corner, setup.ray_count, setup.ray_law), corner.static_load_n)


def radial_footprint_pressure_pa(corner: VehicleCorner, setup: VehicleSetup) -> float:
    """The radial tyre's mean static pressure on flat rigid ground, Pa: the static load over its width times the
    chord its static deflection cuts from its circle. Its rays' columns press the snow over that footprint, whatever
    ground pressure the vehicle's preset states (``VehicleCorner.contact_area_m2`` is the point tyre's)."""
    radius_m, deflection_m = corner.tire_radius_m, tire_static_deflection_m(corner, setup)
    chord_m = 2.0 * math.sqrt(deflection_m * (2.0 * radius_m - deflection_m))
    return corner.static_load_n / (corner.tire_width_m * chord_m)


def root_gain(shortening_m):
    """sqrt(e + c0) - sqrt(c0) of the square-root law, m^0.5, written without their cancellation."""
    root_onset = math.sqrt(RAY_ONSET_COMPRESSION_M)
    return shortening_m / (np.sqrt(shortening_m + RAY_ONSET_COMPRESSION_M) + root_onset)


def ray_law_force_n(tire: RayTire, shortening_m):
    """Each ray's force along it for a shortening along it (>= 0), N (module docstring)."""
    if tire.law == "linear":
        return tire.stiffness_n_per_m * shortening_m
    return tire.stiffness_n_per_m * root_gain(shortening_m)


def ray_spring_energy_j(tire: RayTire, force_n):
    """Elastic energy each ray holds at a force along it (>= 0), J: the law's integral over its shortening."""
    if tire.law == "linear":
        return force_n**2 / (2 * tire.stiffness_n_per_m)
    onset, rate = RAY_ONSET_COMPRESSION_M, tire.stiffness_n_per_m
    root = force_n / rate + math.sqrt(onset)  # sqrt(e + c0)
    shortening = root**2 - onset
    return rate * (2.0 / 3.0 * (root**3 - onset**1.5) - math.sqrt(onset) * shortening)


def flat_load_n(tire: RayTire, deflection_m: float) -> float:
    """Vertical load of the tyre pressed ``deflection_m`` into flat rigid ground, N."""
    cos_angle = np.cos(tire.angle_rad)
    overlap = np.maximum(deflection_m - tire.radius_m * (1.0 - cos_angle), 0.0)
    return float(np.sum(ray_law_force_n(tire, overlap / cos_angle) * cos_angle))


def static_deflection_m(tire: RayTire, load_n: float) -> float:
    """Deflection under ``load_n`` on flat rigid ground, m."""
    from scipy.optimize import brentq

    return brentq(lambda d: flat_load_n(tire, d) - load_n, 0.0, tire.radius_m, xtol=1e-12)


def static_stiffness_n_per_m(tire: RayTire, load_n: float) -> float:
    """dF/d(deflection) at the static load on flat rigid ground (central difference over +-STIFFNESS_STEP_M), N/m."""
    deflection = static_deflection_m(tire, load_n)
    step = STIFFNESS_STEP_M
    return (flat_load_n(tire, deflection + step) - flat_load_n(tire, deflection - step)) / (2 * step)


@dataclass(frozen=True)
class RayMotion:
    """The derivatives of the rays' inputs along motions of the wheel, each with a leading axis of motions
    (``WongContact._radial``: along x, along z) before the rays' shape.

    Attributes:
        overlap: of each ray's overlap, m per unit of motion.
        incidence: of g = cos phi + s sin phi where it is not held at ``MIN_RAY_INCIDENCE``.
        snow: of the column's (z_w, kappa, ln(kappa z_w)).
        rut: of the rut at the column.
        strips: on a snow field, of each strip's level at the column, (motions, strips, ...); else None.
    """

    overlap: np.ndarray
    incidence: np.ndarray
    snow: tuple[np.ndarray, np.ndarray, np.ndarray]
    rut: np.ndarray
    strips: np.ndarray | None = None


@dataclass(frozen=True)
class RayForces:
    """What the rays of one or more tyres do, each of the rays' shape.

    Attributes:
        fx_n, fz_n: force of the ground on the wheel, N.
        sinkage_m: the column's sinkage below the virgin snow surface, m.
        normal_force_n: force along the ray, N.
        d_fz_n: with a ``RayMotion``, the derivative of ``fz_n`` along each of its motions (its leading axis), N
            per unit of motion; else None.
    """

    fx_n: np.ndarray
    fz_n: np.ndarray
    sinkage_m: np.ndarray
    normal_force_n: np.ndarray
    d_fz_n: np.ndarray | None = None


def ray_forces(
    overlap_m,
    cos_angle,
    sin_angle,
    slope,
    stiffness_n_per_m,
    column_area_m2,
    snow,
    rut_sinkage_m,
    tire_stiffness_n_per_m,
    contact_area_m2,
    unilateral,
    motion: RayMotion | None = None,
    law: RayLaw = "linear",
    strips_m: np.ndarray | None = None,
) -> RayForces:
    """The rays' forces on the wheel (module docstring); every argument broadcasts.

    Args:
        overlap_m: vertical overlap of each ray's tip with the virgin snow surface, m.
        cos_angle, sin_angle: of each ray's angle from straight down.
        slope: dz/dx of the virgin surface at each ray's column.
        stiffness_n_per_m, column_area_m2: each ray's rate and column.
        snow: the Wong constants (z_w, kappa, ln(kappa z_w)) at each column as
            ``Scenario.track`` gives them, for a tyre of rate ``tire_stiffness_n_per_m``
            on ``contact_area_m2``; rescaled here to each ray's own kappa.
        rut_sinkage_m: rut at each column, m.
        unilateral: the rays cannot pull (the square-root law's never do).
        motion: the inputs' derivatives along motions of the wheel, for ``RayForces.d_fz_n``.
        law: the rays' law, ``linear`` or ``square-root`` (``RayTire.law``).
        strips_m: on a snow field, the level of each strip under the footprint at each column, (strips, ...), m:
            the square-root law's column presses each strip from its own level (``strips_ray_law``) instead of
            the rut; the linear law keeps the rut (their mean).
    """
    max_sinkage_m, kappa_per_m, log_kappa_max_sinkage = snow
    incidence = np.maximum(cos_angle + slope * sin_angle, MIN_RAY_INCIDENCE)
    if law == "square-root":
        return _square_root_ray_forces(
            overlap_m, cos_angle, sin_angle, incidence, stiffness_n_per_m, column_area_m2, snow, rut_sinkage_m,
            tire_stiffness_n_per_m, contact_area_m2, motion, strips_m,
        )  # fmt: skip
    vertical_rate = stiffness_n_per_m * cos_angle / incidence
    # kappa = k_v / (a P_w): the track's kappa times (k_v / k_u) (A_c / a); one ray of the point tyre scales by 1.
    scale = (vertical_rate / tire_stiffness_n_per_m) * (contact_area_m2 / column_area_m2)
    ray_kappa = kappa_per_m * scale
    depth_m = equilibrium_depth_m(overlap_m, max_sinkage_m, ray_kappa, log_kappa_max_sinkage + np.log(scale))
    law_sinkage_m = max_sinkage_m - depth_m
    sinkage_m = np.maximum(law_sinkage_m, rut_sinkage_m)
    free_compression_m = overlap_m - sinkage_m
    compression_m = np.where(unilateral, np.maximum(free_compression_m, 0.0), free_compression_m)
    fz_n = vertical_rate * compression_m
    along_n = fz_n / cos_angle
    d_fz_n = None
    if motion is not None:
        d_log_rate = -motion.incidence / incidence  # d ln(k_v) = -dg / g, and so of the ray's kappa scale
        d_max_sinkage, d_kappa, d_log_term = motion.snow
        d_ray_kappa = d_kappa * scale + ray_kappa * d_log_rate
        # Where the law sinks the column, its depth r = w / kappa solves w + ln w = y, and w' = w / (1 + w).
        omega = depth_m * ray_kappa
        d_y = d_ray_kappa * (max_sinkage_m - overlap_m) + ray_kappa * (d_max_sinkage - motion.overlap)
        d_depth = (
            omega / (1.0 + omega) * (d_y + d_log_term + d_log_rate) / ray_kappa - depth_m * d_ray_kappa / ray_kappa
        )
        held = depth_m == max_sinkage_m  # no overlap, bare ground, or the law held at z_w: no sinkage of its own
        d_law = np.where(held, 0.0, d_max_sinkage - d_depth)
        d_sinkage = np.where(rut_sinkage_m > law_sinkage_m, motion.rut, d_law)
        slack = np.logical_and(unilateral, free_compression_m < 0.0)
        d_fz_n = np.where(slack, 0.0, vertical_rate * (d_log_rate * compression_m + motion.overlap - d_sinkage))
    return RayForces(-along_n * sin_angle, fz_n, sinkage_m, along_n, d_fz_n)


def square_root_ray_law(
    overlap_m, incidence, axial_rate, column_strength_n, max_sinkage_m, top_t=0.0, bottom_t=-np.inf
) -> np.ndarray:
    """t = ln(r / z_w) of the snow column a square-root ray presses to equilibrium, for rays whose tips are in the
    snow (overlap > 0, z_w > 0): r is the depth left below the compacted column, so that its sinkage is
    z_w (1 - e^t) and the Wong pressure on it P_w ln(z_w / r) = -P_w t.

    The ray's vertical force K (s - sqrt(c0)), K = k cos phi, s = sqrt(c0 + e) and the shortening
    e = (overlap - z) / g, carries the column's a P_w (-t): H(t) = K (s - sqrt(c0)) + a P_w t = 0, increasing in
    t. At t = 0 (no sinkage) H is the ray's force on rigid ground, > 0; at no shortening, t = ln(1 - overlap / z_w),
    H < 0, and where the ray reaches through the compactible depth any t below -(force on rigid ground) / (a P_w)
    gives H < 0. Solved by ``scipy.optimize.elementwise.find_root`` (Chandrupatla's bracketing) to the last bits;
    the plugin solves it by its own safeguarded Halley iteration, and the two agree (``test_native_setups``).

    Args:
        overlap_m, incidence: the ray's overlap with the virgin surface and g (module docstring).
        axial_rate: K = k cos phi, N/m^0.5.
        column_strength_n: a P_w of the column, N.
        max_sinkage_m: z_w at the column, m (> 0).
        top_t, bottom_t: the root is sought in [bottom_t, top_t] only (``strips_ray_law``'s pieces), where H
            changes sign.
    """
    from scipy.optimize import elementwise

    def balance(t, overlap, g, rate, strength, max_sinkage):
        shortening = (overlap + max_sinkage * np.expm1(t)) / g  # expm1: no cancellation of z_w against z_w e^t
        return rate * root_gain(np.maximum(shortening, 0.0)) + strength * t

    rigid_n = axial_rate * root_gain(overlap_m / incidence)
    through = overlap_m >= max_sinkage_m
    low = -rigid_n / column_strength_n - 1.0
    no_shortening = np.log1p(-np.where(through, 0.0, overlap_m / max_sinkage_m))
    low = np.maximum(np.where(through, low, np.maximum(low, no_shortening)), bottom_t)
    arguments = (overlap_m, incidence, axial_rate, column_strength_n, max_sinkage_m)
    result = elementwise.find_root(balance, (low, np.broadcast_to(top_t, low.shape)), args=arguments)
    if not np.all(result.success):
        raise ArithmeticError(f"the square-root ray law found no root (find_root status {np.unique(result.status)})")
    return result.x


def strips_ray_law(overlap_m, incidence, axial_rate, column_strength_n, max_sinkage_m, strips_m):
    """The square-root ray's column over strips at their own levels (a snow field's, under a tyre that meets
    an old rut over part of its width), for rays in the snow (overlap > 0, z_w > 0), each of shape (n,).

    The column's area is shared equally by its strips (``strips_m``, (strips, n); a level below z_w counts as
    z_w, where the strip is pressed through and holds the column). A strip
    carries nothing until the column reaches its level r_j (snow pressed to r_j is rigid up to the pressure that
    pressed it, on the plastic reload), and the Wong pressure of the column's z_w beyond it: with a share f of
    the strips reached, the column carries f a P_w (-t) at t = ln(1 - z / z_w). The ray's balance
    H_f(t) = K (s - sqrt(c0)) + f a P_w t (``square_root_ray_law``) then rises with t between two levels and
    jumps up at each (fewer strips reached): the column stops at the shallowest level where H_f, with the strips
    at and above it reached, is <= 0 (it stands on them, the ray's force between the pressures either side), or
    inside the piece below a level where H_f changes sign (a root of ``square_root_ray_law`` with f a P_w, in
    that piece). One strip is the rut's law: the virgin law's root where deeper, else the rut.

    Returns:
        (sinkage_m, t of an interior root or NaN, the share f of the strips carrying, the strip whose level
        holds the column or -1), each of shape (n,).
    """
    count = strips_m.shape[0]
    levels = np.minimum(strips_m, max_sinkage_m)
    order = np.argsort(levels, axis=0, kind="stable")
    ordered = np.take_along_axis(levels, order, axis=0)
    share = np.sum(levels[None, :, :] <= ordered[:, None, :], axis=1) / count  # of the strips at each level or above
    with np.errstate(divide="ignore"):
        level_t = np.log1p(-ordered / max_sinkage_m)  # -inf at z_w

    def balance(t, share):
        shortening = np.maximum(overlap_m + max_sinkage_m * np.expm1(t), 0.0) / incidence
        return axial_rate * root_gain(shortening) + share * column_strength_n * t

    below_t = np.concatenate([level_t[1:], np.full((1, level_t.shape[1]), -np.inf)])
    at_level = balance(level_t, share) <= 0.0  # at t = -inf (z_w) the balance is -inf
    below = balance(below_t, share) <= 0.0
    piece = np.argmax(below, axis=0)  # the first piece whose bottom balances: the last one always does
    rays = np.arange(levels.shape[1])
    held = at_level[piece, rays]
    f = share[piece, rays]
    sinkage = ordered[piece, rays].copy()
    t = np.full(sinkage.shape, np.nan)
    free = ~held
    if np.any(free):
        t[free] = square_root_ray_law(
            overlap_m[free], incidence[free], axial_rate[free], f[free] * column_strength_n[free],
            max_sinkage_m[free], level_t[piece, rays][free], below_t[piece, rays][free],
        )  # fmt: skip
        sinkage[free] = -max_sinkage_m[free] * np.expm1(t[free])
    return sinkage, t, f, np.where(held, order[piece, rays], -1)


def _square_root_ray_forces(
    overlap_m,
    cos_angle,
    sin_angle,
    incidence,
    stiffness,
    column_area_m2,
    snow,
    rut_sinkage_m,
    tire_stiffness_n_per_m,
    contact_area_m2,
    motion: RayMotion | None,
    strips_m: np.ndarray | None = None,
) -> RayForces:
    """``ray_forces`` of the square-root law (``square_root_ray_law``; over a snow field's strips
    ``strips_ray_law``): unilateral, as the radial tyre is."""
    max_sinkage_m, kappa_per_m, _ = snow
    overlap_m, incidence, max_sinkage_m, kappa_per_m, rut_sinkage_m = np.broadcast_arrays(
        *(np.asarray(value, dtype=float) for value in (overlap_m, incidence, max_sinkage_m, kappa_per_m, rut_sinkage_m))
    )
    axial_rate = np.broadcast_to(stiffness * cos_angle, overlap_m.shape)
    # a P_w of the column: kappa = k_u / (A_c P_w) at the track.
    strength_n = np.broadcast_to(column_area_m2 * tire_stiffness_n_per_m / contact_area_m2, overlap_m.shape)
    strength_n = strength_n / kappa_per_m
    active = (overlap_m > 0.0) & (max_sinkage_m > 0.0)
    log_depth = np.zeros(overlap_m.shape)
    share = np.ones(overlap_m.shape)  # of the column's strips that carry it
    if strips_m is None:
        if np.any(active):
            log_depth[active] = square_root_ray_law(
                overlap_m[active], incidence[active], axial_rate[active], strength_n[active], max_sinkage_m[active]
            )
        law_sinkage_m = np.where(active, -max_sinkage_m * np.expm1(log_depth), 0.0)
        on_level = rut_sinkage_m > law_sinkage_m  # the column stands on the rut
        sinkage_m = np.maximum(law_sinkage_m, rut_sinkage_m)
    else:
        strips_m = np.broadcast_to(strips_m, (strips_m.shape[0], *overlap_m.shape))
        sinkage_m = np.min(np.minimum(strips_m, max_sinkage_m), axis=0)  # out of the snow: the column's top
        holder = np.full(overlap_m.shape, -1)  # the strip whose level holds the column
        if np.any(active):
            sinkage, t, f, held_by = strips_ray_law(
                overlap_m[active], incidence[active], axial_rate[active], strength_n[active], max_sinkage_m[active],
                strips_m[:, active],
            )  # fmt: skip
            sinkage_m[active], share[active], holder[active] = sinkage, f, held_by
            log_depth[active] = np.where(held_by < 0, t, 0.0)
        on_level = holder >= 0
    grown = np.expm1(log_depth)  # e^t - 1
    # The radial tyre only pushes (models refuse it a bilateral contact): a ray that would lengthen is slack.
    free_shortening_m = (overlap_m - sinkage_m) / incidence
    shortening_m = np.maximum(free_shortening_m, 0.0)
    onset = RAY_ONSET_COMPRESSION_M
    root = np.sqrt(onset + shortening_m)
    fz_n = axial_rate * root_gain(shortening_m)
    along_n = fz_n / cos_angle
    d_fz_n = None
    if motion is not None:
        d_max_sinkage, d_kappa, _ = motion.snow
        d_strength = -strength_n * d_kappa / kappa_per_m
        # dH = 0 with H(t; overlap, g, z_w, f a P_w): K ds + f a P_w dt + t f d(a P_w), 2 g s ds = dN - (s^2 - c0) dg,
        # N = overlap - z_w + z_w e^t; then dz = -(e^t - 1) dz_w - z_w e^t dt.
        law_shortening = np.where(active, (overlap_m + max_sinkage_m * grown) / incidence, 0.0)
        spread = axial_rate / (2 * incidence * np.sqrt(onset + law_shortening))
        d_t = -(
            spread * (motion.overlap + grown * d_max_sinkage - law_shortening * motion.incidence)
            + log_depth * (share * d_strength)
        ) / (spread * max_sinkage_m * (grown + 1.0) + share * strength_n)
        d_law = np.where(active, -grown * d_max_sinkage - max_sinkage_m * (grown + 1.0) * d_t, 0.0)
        if strips_m is None:
            d_level = motion.rut
        else:  # the holding strip's level, or z_w where it is pressed through
            index = np.maximum(holder, 0)[None, None]
            d_strip = np.take_along_axis(np.broadcast_to(motion.strips, (2, *strips_m.shape)), index, axis=1)[:, 0]
            through = np.take_along_axis(strips_m, index[0], axis=0)[0] >= max_sinkage_m
            d_level = np.where(through, d_max_sinkage, d_strip)
        d_sinkage = np.where(on_level, d_level, d_law)
        d_shortening = (motion.overlap - d_sinkage - shortening_m * motion.incidence) / incidence
        d_fz_n = np.where(free_shortening_m < 0.0, 0.0, axial_rate / (2 * root) * d_shortening)
    return RayForces(-along_n * sin_angle, fz_n, sinkage_m, along_n, d_fz_n)


def traction_limit_n(normal_force_n, contact_area_m2, snowy):
    """Largest tractive force of the ground on a tyre, N: Mohr-Coulomb shear of snow, or friction on bare ground."""
    normal_force_n = np.maximum(normal_force_n, 0.0)
    shear = contact_area_m2 * SNOW_COHESION_PA + normal_force_n * math.tan(math.radians(SNOW_FRICTION_ANGLE_DEG))
    shear = np.where(normal_force_n > 0.0, shear, 0.0)  # a wheel in the air has no traction
    return np.where(snowy, shear, BARE_GROUND_FRICTION * normal_force_n)


def rolling_resistance_n(normal_force_n):
    """The tyre's own rolling resistance, N (``ROLLING_RESISTANCE_COEFFICIENT`` of its load)."""
    return ROLLING_RESISTANCE_COEFFICIENT * np.maximum(normal_force_n, 0.0)
