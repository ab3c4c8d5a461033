"""The snow: its cover (``SnowCover``), the modified Wong snow-sinkage law and the tyre-snow contact law.

Report eqs. 4-10 ([R], [C] and [N] in ``params``), as [N] sections 3-4 read them.
A tyre spring k_u on a constant contact area A_c presses on snow of strength
P_w = C_r rho_0 and maximum sinkage z_w = h (1 - rho_0 / rho_eff). With overlap
delta of the undeformed tyre into the virgin snow surface and sinkage d, eq. 9
balances snow pressure against tyre pressure:

    P_w (-ln(1 - d / z_w)) = k_u (delta - d) / A_c.

Write r = z_w - d for the snow depth still compressible and kappa = k_u / (A_c P_w):
eq. 9 becomes ln(kappa r) + kappa r = kappa (z_w - delta) + ln(kappa z_w), whose
solution is r = omega(y) / kappa with omega the Wright omega function. That is
exact to round-off, vectorised, and needs no iteration; it replaces the report's
table of candidate sinkages. Solving for r rather than d keeps full precision when
the snow is nearly fully compacted (d -> z_w), where 1 - d / z_w would cancel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from snowcontact.errors import (
    ParameterError,
    check_below,
    check_choice,
    check_finite,
    check_non_negative,
    check_positive,
)
from snowcontact.params import (
    BULLDOZING_COHESION_SHARE,
    BULLDOZING_KPC,
    BULLDOZING_KPGAMMA,
    CRREL_EQ7_FINAL_DENSITY_GCC,
    CRREL_EQ7_FINAL_DENSITY_GCC_PER_KPA,
    CRREL_FINAL_DENSITY_GCC,
    FINAL_DENSITY_GCC,
    FINAL_DENSITY_WIDTH_M,
    ICE_DENSITY_GCC,
    MAX_SNOW_DEPTH_M,
    MIN_SNOW_DENSITY_GCC,
    SNOW_COHESION_PA,
    SNOW_STRENGTH_PA_PER_GCC,
    STANDARD_GRAVITY_MPS2,
    TRAILING_DEPTH_SCALE_M,
    snow_strength_pa,
)

if TYPE_CHECKING:
    from snowcontact.scenario import Scenario
    from snowcontact.vehicles import VehicleCorner


FinalDensityReading = Literal["crrel", "crrel-eq7", "literal", "alternative"]
FINAL_DENSITY_READINGS: tuple[str, ...] = get_args(FinalDensityReading)
SnowMemory = Literal["plastic", "elastic"]
SNOW_MEMORIES: tuple[str, ...] = get_args(SnowMemory)


@dataclass(frozen=True)
class SnowCover:
    """A snow cover over the ground, bumps included ([N] section 3).

    The defaults are the physical readings; ``SnowCover.as_in_report`` gives the
    report's, which reproduce it.

    Attributes:
        depth_m: snow depth h, m; 0 is bare ground.
        density_gcc: initial snow density rho_0, g/cm^3 (the unit of [R] and of
            users; ``density_kg_m3`` gives SI).
        final_density: the density the snow compacts to under the tyre:
            ``crrel`` (default) the CRREL value for the tyre's contact pressure,
            0.50-0.65 g/cm^3 [C]; ``crrel-eq7`` [C] eq. 7's fit, linear in that
            pressure (0.65 g/cm^3 for the HMMWV, at most ice); or a reading of [R] eq. 6's garbled effective
            final density, ``literal`` rho_f (1 + b_s/b) (1.19 g/cm^3 for the
            HMMWV: above ice, the report's reading) or ``alternative`` rho_f (1 +
            b/b_s) ([N] section 3).
        memory: ``plastic`` (default: compacted snow keeps its rut, [N] section 4)
            or ``elastic`` (the report's memoryless law).
    """

    depth_m: float = 0.0
    density_gcc: float = 0.25
    final_density: FinalDensityReading = "crrel"
    memory: SnowMemory = "plastic"

    @classmethod
    def as_in_report(cls, depth_m: float = 0.0, density_gcc: float = 0.25) -> SnowCover:
        """The report's readings: literal final density, elastic snow (what reproduces it)."""
        return cls(depth_m, density_gcc, final_density="literal", memory="elastic")

    def __post_init__(self) -> None:
        check_non_negative("snow_depth_m", self.depth_m)
        if self.depth_m > MAX_SNOW_DEPTH_M:
            raise ParameterError("snow_depth_m", self.depth_m, f"[0, {MAX_SNOW_DEPTH_M:g}] m (params.MAX_SNOW_DEPTH_M)")
        check_finite("snow_density_gcc", self.density_gcc)
        if not MIN_SNOW_DENSITY_GCC <= self.density_gcc < ICE_DENSITY_GCC:
            raise ParameterError(
                "snow_density_gcc",
                self.density_gcc,
                f"[{MIN_SNOW_DENSITY_GCC:g}, {ICE_DENSITY_GCC:g}) g/cm^3: snow, no lighter than the lightest new snow "
                "and lighter than ice",
            )
        check_choice("final_density", self.final_density, FINAL_DENSITY_READINGS)
        check_choice("snow_memory", self.memory, SNOW_MEMORIES)

    @property
    def density_kg_m3(self) -> float:
        return self.density_gcc * 1e3

    @property
    def is_bare(self) -> bool:
        return self.depth_m == 0.0

    def effective_final_density_gcc(self, tire_width_m: float, ground_pressure_pa: float) -> float:
        """The density the snow compacts to under a tyre of this width and static ground pressure, g/cm^3.

        ``crrel``: [C]'s table for the pressure; ``crrel-eq7``: [C] eq. 7's fit of it, at most ice; ``literal``,
        ``alternative``: [R] eq. 6's rho_eff.
        """
        check_positive("tire_width_m", tire_width_m)
        check_positive("ground_pressure_pa", ground_pressure_pa)
        if self.final_density == "crrel":
            return next(rho for above_pa, rho in reversed(CRREL_FINAL_DENSITY_GCC) if ground_pressure_pa > above_pa)
        if self.final_density == "crrel-eq7":
            fit = CRREL_EQ7_FINAL_DENSITY_GCC + CRREL_EQ7_FINAL_DENSITY_GCC_PER_KPA * ground_pressure_pa / 1e3
            return min(fit, ICE_DENSITY_GCC)
        ratio = FINAL_DENSITY_WIDTH_M / tire_width_m
        if self.final_density == "alternative":
            ratio = 1.0 / ratio
        return FINAL_DENSITY_GCC * (1.0 + ratio)

    def strength_pa(self) -> float:
        """P_w = C_r rho_0 ([R] eq. 5), Pa."""
        return snow_strength_pa(self.density_gcc)


@dataclass(frozen=True)
class WongSnowLaw:
    """The sinkage law for one tyre on one snow cover.

    Attributes:
        max_sinkage_m: z_w, asymptotic sinkage, m (0 for bare ground).
        strength_pa: P_w, snow strength, Pa.
        tire_stiffness_n_per_m: k_u, N/m.
        contact_area_m2: A_c, m^2.
        final_density_gcc: the density the snow compacts to, g/cm^3 (0 if not built from a cover).
    """

    max_sinkage_m: float
    strength_pa: float
    tire_stiffness_n_per_m: float
    contact_area_m2: float
    final_density_gcc: float = 0.0

    @classmethod
    def for_corner(cls, snow: SnowCover, corner: VehicleCorner) -> WongSnowLaw:
        """Build the law, rejecting a density at or above the effective final density."""
        final_gcc = snow.effective_final_density_gcc(corner.tire_width_m, corner.static_ground_pressure_pa)
        check_below(
            "snow_density_gcc",
            snow.density_gcc,
            final_gcc,
            f"the effective final density {final_gcc:.4g} g/cm^3 "
            f"({snow.final_density} reading, tire width {corner.tire_width_m} m)",
        )
        return cls(
            max_sinkage_m=wong_max_sinkage_m(snow.depth_m, snow.density_gcc, final_gcc),
            strength_pa=snow.strength_pa(),
            tire_stiffness_n_per_m=corner.tire_stiffness_n_per_m,
            contact_area_m2=corner.contact_area_m2,
            final_density_gcc=final_gcc,
        )

    def __post_init__(self) -> None:
        check_non_negative("max_sinkage_m", self.max_sinkage_m)
        check_positive("strength_pa", self.strength_pa)
        check_positive("tire_stiffness_n_per_m", self.tire_stiffness_n_per_m)
        check_positive("contact_area_m2", self.contact_area_m2)

    @property
    def kappa_per_m(self) -> float:
        """k_u / (A_c P_w): tyre pressure per metre of overlap in units of P_w, 1/m."""
        return wong_kappa_per_m(self.tire_stiffness_n_per_m, self.contact_area_m2, self.strength_pa)

    def sinkage_at_pressure_m(self, pressure_pa):
        """Report eq. 4: sinkage under a ground pressure, m."""
        return self.max_sinkage_m * -np.expm1(-np.asarray(pressure_pa) / self.strength_pa)

    def compressible_depth_m(self, overlap_m):
        """r = z_w - d at equilibrium for a tyre overlap with the virgin surface, m.

        Exact closed form (module docstring); r = z_w where there is no overlap.
        """
        overlap_m = np.asarray(overlap_m, dtype=float)
        if self.max_sinkage_m == 0.0:
            return np.zeros_like(overlap_m)
        kappa = self.kappa_per_m
        return equilibrium_depth_m(overlap_m, self.max_sinkage_m, kappa, math.log(kappa * self.max_sinkage_m))

    def sinkage_m(self, overlap_m):
        """Equilibrium sinkage d of report eq. 9 on virgin snow, m."""
        return self.max_sinkage_m - self.compressible_depth_m(overlap_m)

    def compaction_resistance_n(self, sinkage_m, tire_width_m: float, from_sinkage_m=0.0):
        """Bekker's compaction resistance R_c = b * integral of p(z) dz from ``from_sinkage_m`` to d, N.

        The work of compacting a track of width b per metre of travel
        (``compaction_work_j_per_m2``). ``from_sinkage_m`` is a rut the tyre meets:
        only the snow below it is compacted anew. 0 on bare ground.
        """
        return compaction_resistance_n(tire_width_m, sinkage_m, from_sinkage_m, self.max_sinkage_m, self.strength_pa)

    def overlap_at_pressure_m(self, pressure_pa):
        """Overlap at which the tyre stands at equilibrium under this ground pressure, m.

        The inverse of the equilibrium solve, by eq. 4 and the tyre spring.
        """
        pressure_pa = np.asarray(pressure_pa, dtype=float)
        tire_deflection_m = pressure_pa * self.contact_area_m2 / self.tire_stiffness_n_per_m
        return self.sinkage_at_pressure_m(pressure_pa) + tire_deflection_m


def compaction_work_j_per_m2(sinkage_m, max_sinkage_m, strength_pa):
    """Work of compacting snow by ``sinkage_m`` per unit area, the integral of p(z) dz, J/m^2; arrays broadcast.

    Wong's p(z) = -P_w ln(1 - z/z_w) integrates to P_w z_w (1 - u + u ln u), u =
    1 - d/z_w (substitute s = 1 - z/z_w: the antiderivative of ln s is s ln s - s).
    0 where there is no snow (z_w = 0).
    """
    max_sinkage_m = np.asarray(max_sinkage_m, dtype=float)
    snowy = max_sinkage_m > 0.0
    u = np.clip(1.0 - np.asarray(sinkage_m, dtype=float) / np.where(snowy, max_sinkage_m, 1.0), 0.0, 1.0)
    from scipy.special import xlogy  # here: importing scipy.special costs a third of a second

    return np.where(snowy, strength_pa * max_sinkage_m * (1.0 - u + xlogy(u, u)), 0.0)


def compaction_resistance_n(width_m, sinkage_m, met_sinkage_m, max_sinkage_m, strength_pa):
    """Bekker's compaction resistance R_c = b * integral of p(z) dz from the rut met to the sinkage, N.

    Only the snow below the rut met is compacted anew; arrays broadcast (the law's
    constants may vary along the track).
    """
    pressed = compaction_work_j_per_m2(sinkage_m, max_sinkage_m, strength_pa)
    already = compaction_work_j_per_m2(met_sinkage_m, max_sinkage_m, strength_pa)
    return width_m * np.maximum(pressed - already, 0.0)


BULLDOZING_COHESIVE_PA = BULLDOZING_COHESION_SHARE * SNOW_COHESION_PA * BULLDOZING_KPC
"""0.67 c K_pc of [W]'s bulldozing resistance (``bulldozing_resistance_n``), Pa."""
BULLDOZING_WEIGHT_PER_M = 0.5 * BULLDOZING_KPGAMMA * 1000.0 * STANDARD_GRAVITY_MPS2 / SNOW_STRENGTH_PA_PER_GCC
"""0.5 gamma K_pgamma / P_w of [W]'s bulldozing resistance, 1/m: the snow's unit weight gamma = rho_0 g with
rho_0 = P_w / C_r ([R] eq. 5; 1000 kg/m^3 per g/cm^3)."""


def bulldozing_resistance_n(width_m, strength_pa, bottom_m, top_m=0.0):
    """[W]'s bulldozing resistance of a face ``width_m`` wide that pushes the snow from ``top_m`` to ``bottom_m``
    below its surface (0 where bottom <= top), N: the passive earth pressure 0.67 c K_pc + gamma z K_pgamma of
    snow of cohesion c and friction angle phi (``params``) and of the unit weight of its strength P_w
    (``BULLDOZING_WEIGHT_PER_M``), integrated over the face's depths: from the surface (top 0) b (0.67 c z K_pc +
    0.5 gamma z^2 K_pgamma). Arrays broadcast.

    Wong's law compacts the snow under a tyre or the belly: what they push ahead is the snow that compaction below
    them cannot absorb (``WongContact._wheel_forces``, ``belly_forces_n``).
    """

    def from_surface(depth_m):
        depth_m = np.maximum(depth_m, 0.0)
        return depth_m * (BULLDOZING_COHESIVE_PA + BULLDOZING_WEIGHT_PER_M * strength_pa * depth_m)

    return width_m * (from_surface(bottom_m) - from_surface(np.minimum(top_m, bottom_m)))


def law_depth_m(max_sinkage_m, strength_pa, final_density_gcc):
    """The snow depth h = z_w / (1 - rho_0 / rho_f) of the law's local constants, rho_0 = P_w / C_r ([R] eqs.
    5-6), m: wherever they vary along the track. Arrays broadcast."""
    return np.asarray(max_sinkage_m, dtype=float) / (
        1.0 - np.asarray(strength_pa) / snow_strength_pa(final_density_gcc)
    )


def trailing_resistance_n(coefficient, load_n, met_sinkage_m, max_sinkage_m, strength_pa, final_density_gcc):
    """Motion resistance of a wheel in the rut of wheels ahead of it on its track, N ([C] eq. 8, params
    ``TRAILING_RESISTANCE_COEFFICIENTS``): its ``coefficient`` times max(h / 0.22 m, 1) times its (vertical) load,
    where it meets a rut (``met_sinkage_m`` > 0); 0 elsewhere. On a snow field the wheels counted through are the
    lane's (``SnowField.wheels_through``), and a wheel meeting a rut over part of its width meets all of the term
    (assumption: [C]'s wheels ran in each other's ruts). The Wong law compacts nothing below a rut a wheel as heavy
    left: this is what the field data find there, the snow falling back into the rut and springing back under it.

    h is the local snow depth (``law_depth_m``). Arrays broadcast.
    """
    depth_m = law_depth_m(max_sinkage_m, strength_pa, final_density_gcc)
    ratio = np.maximum(depth_m / TRAILING_DEPTH_SCALE_M, 1.0)
    loaded = np.maximum(load_n, 0.0)
    return np.where(np.asarray(met_sinkage_m) > 0.0, coefficient * ratio * loaded, 0.0)


def wong_max_sinkage_m(depth_m, density_gcc, final_density_gcc):
    """z_w = h (1 - rho_0 / rho_eff), the asymptotic sinkage ([R] eq. 6), m; scalars or arrays."""
    return depth_m * (1.0 - density_gcc / final_density_gcc)


def wong_kappa_per_m(tire_stiffness_n_per_m, contact_area_m2, strength_pa):
    """kappa = k_u / (A_c P_w): tyre pressure per metre of overlap in units of P_w, 1/m; scalars or arrays."""
    return tire_stiffness_n_per_m / (contact_area_m2 * strength_pa)


def equilibrium_depth_m(overlap_m, max_sinkage_m, kappa_per_m, log_kappa_max_sinkage):
    """Closed-form compressible depth r = omega(y) / kappa (module docstring), m.

    Every argument may be an array (one law per element, as in a batch). r = z_w
    where there is no overlap. For bare ground (z_w = 0) pass kappa = 1 and a log
    term of 0: r is then 0.
    """
    y = kappa_per_m * (max_sinkage_m - overlap_m) + log_kappa_max_sinkage
    from scipy.special import wrightomega  # here: importing scipy.special costs a third of a second

    depth = np.real(wrightomega(y)) / kappa_per_m
    return np.where(overlap_m > 0.0, np.minimum(depth, max_sinkage_m), max_sinkage_m)


def spring_force_n(overlap_m, sinkage_m, tire_stiffness_n_per_m, unilateral):
    """Tyre spring force over the overlap beyond the sinkage; no pull where ``unilateral`` (bool or array)."""
    compression_m = overlap_m - sinkage_m
    compression_m = np.where(unilateral, np.maximum(compression_m, 0.0), compression_m)
    return tire_stiffness_n_per_m * compression_m


def contact_law(
    law: WongSnowLaw, overlap_m, rut_sinkage_m=0.0, unilateral: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The contact law: a pure function of the tyre's overlap and the rut under it.

    Args:
        law: the snow law (``max_sinkage_m == 0`` is bare, rigid ground).
        overlap_m: overlap of the undeformed tyre with the virgin snow surface
            (ground on bare ground), m; positive into the surface. Any shape.
        rut_sinkage_m: sinkage already pressed into the snow here by earlier
            loads, m (0 for virgin snow, and always 0 for the elastic law).
            Compacted snow is rigid until the load exceeds what made the rut,
            then follows the virgin curve ([N] section 4).
        unilateral: the tyre cannot pull on the ground (default); False gives
            the report's bilateral linear spring.

    Returns:
        (normal_force_n, sinkage_m), both shaped like ``overlap_m``.
    """
    snowy = law.max_sinkage_m > 0.0
    kappa = law.kappa_per_m if snowy else 1.0
    constants = (law.max_sinkage_m, kappa, math.log(kappa * law.max_sinkage_m) if snowy else 0.0)
    return local_contact_law(overlap_m, rut_sinkage_m, constants, law.tire_stiffness_n_per_m, unilateral)


def local_contact_law(overlap_m, rut_sinkage_m, snow, tire_stiffness_n_per_m, unilateral):
    """``contact_law`` on the law's constants at each position, ``snow = (z_w, kappa, ln(kappa z_w))``.

    For a snow field whose depth or density varies along the track (``Scenario.track``);
    bare positions carry kappa = 1 and a zero log term (``equilibrium_depth_m``).
    """
    max_sinkage_m, kappa_per_m, log_kappa_max_sinkage = snow
    depth_m = equilibrium_depth_m(overlap_m, max_sinkage_m, kappa_per_m, log_kappa_max_sinkage)
    sinkage_m = np.maximum(max_sinkage_m - depth_m, rut_sinkage_m)
    return spring_force_n(overlap_m, sinkage_m, tire_stiffness_n_per_m, unilateral), sinkage_m


class RutMemory:
    """Plastic rut along one track: sinkage per node, linear between nodes.

    This is the only mutable state of the snow. Simulations read it while
    stepping and ``commit`` once per completed step, so the contact law itself
    stays free of side effects. Outside the grid the snow is virgin.

    Node k lies at ``start_m + k spacing_m``. The array holds nodes
    ``first_node`` ... ``first_node + size - 1``: ``advance`` drops the nodes
    behind a moving vehicle, so a long route's rut is held in a window of
    constant size, node for node what the whole rut would hold there.

    Args:
        start_m, end_m: track extent along x (of the nodes held at first), m.
        spacing_m: node spacing, m.
    """

    def __init__(self, start_m: float, end_m: float, spacing_m: float = 0.002) -> None:
        from snowcontact.scenario import MEMORY_BUDGET_BYTES

        check_positive("rut_spacing_m", spacing_m)
        check_finite("start_m", start_m)
        if not check_finite("end_m", end_m) > start_m:
            raise ParameterError("end_m", end_m, f"a finite end beyond the start {start_m:g} m")
        longest_m = MEMORY_BUDGET_BYTES / 8 * spacing_m
        if end_m - start_m > longest_m:
            raise ParameterError(
                "end_m",
                f"{end_m:g} (a rut {end_m - start_m:g} m long)",
                f"a rut of at most {longest_m:.4g} m within the {MEMORY_BUDGET_BYTES / 1e9:g} GB memory budget",
            )
        self.start_m = float(start_m)
        self.spacing_m = float(spacing_m)
        self.first_node = 0
        node_count = math.ceil((end_m - start_m) / spacing_m) + 1
        self.sinkage_nodes_m = np.zeros(max(node_count, 2))
        self.wheels_through = 0
        """Wheels that have run along the rut (each MuJoCo run in it counts its wheels on a track once it has run to
        its end; the analytic quarter-car's runs are not counted): a later run's wheels are the next ones through
        (``trailing_resistance_n``)."""

    @property
    def x_m(self) -> np.ndarray:
        """Positions of the nodes held, m."""
        return self.start_m + self.spacing_m * np.arange(self.first_node, self.first_node + self.sinkage_nodes_m.size)

    def sinkage_m(self, x_m: float) -> float:
        """Rut sinkage at x, m (linear between nodes)."""
        position = (x_m - self.start_m) / self.spacing_m
        node = math.floor(position)
        index = node - self.first_node
        if index < 0 or index >= self.sinkage_nodes_m.size - 1:
            return 0.0
        fraction = position - node
        nodes = self.sinkage_nodes_m
        return (1.0 - fraction) * nodes[index] + fraction * nodes[index + 1]

    def _segments(self, x_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each x of an array: whether it lies between held nodes, the node before it, and how far on."""
        position = (np.asarray(x_m, dtype=float) - self.start_m) / self.spacing_m
        node = np.floor(position)
        index = node - self.first_node
        inside = (index >= 0) & (index < self.sinkage_nodes_m.size - 1)
        return inside, np.where(inside, index, 0).astype(int), position - node

    def sinkage_at_m(self, x_m) -> np.ndarray:
        """``sinkage_m`` at each x of an array, m (the same arithmetic, so the same values)."""
        inside, safe, fraction = self._segments(x_m)
        nodes = self.sinkage_nodes_m
        values = (1.0 - fraction) * nodes[safe] + fraction * nodes[safe + 1]
        return np.where(inside, values, 0.0)

    def gradient_at_m(self, x_m) -> np.ndarray:
        """d/dx of ``sinkage_at_m`` at each x of an array: the gradient between the nodes around it."""
        inside, safe, _ = self._segments(x_m)
        nodes = self.sinkage_nodes_m
        return np.where(inside, (nodes[safe + 1] - nodes[safe]) / self.spacing_m, 0.0)

    def copy(self) -> RutMemory:
        twin = RutMemory.__new__(RutMemory)
        twin.start_m, twin.spacing_m, twin.first_node = self.start_m, self.spacing_m, self.first_node
        twin.sinkage_nodes_m = self.sinkage_nodes_m.copy()
        twin.wheels_through = self.wheels_through
        return twin

    def advance(self, x_m: float) -> None:
        """Drop the nodes behind x (in place: the array keeps its size and address); the nodes that enter ahead
        are virgin. Nothing may read or press the rut behind x afterwards."""
        shift = math.floor((x_m - self.start_m) / self.spacing_m) - self.first_node
        if shift <= 0:
            return
        nodes = self.sinkage_nodes_m
        kept = max(nodes.size - shift, 0)
        nodes[:kept] = nodes[nodes.size - kept :]
        nodes[kept:] = 0.0
        self.first_node += shift

    def _held(self, first: int, last: int) -> tuple[int, int]:
        """The nodes of [first, last] that are held, as (first, last) node numbers."""
        return max(first, self.first_node), min(last, self.first_node + self.sinkage_nodes_m.size - 1)

    def press(self, column_x_m: np.ndarray, column_sinkage_m: np.ndarray) -> tuple[int, int] | None:
        """Press the nodes under a footprint of columns (shape (n,)): each keeps its deepest sinkage.

        Between the first and last column the footprint's sinkage is linear between
        columns; a radial tyre's rays press it so at the end of every step. The
        columns are taken in order of x (a buried tyre's rays cross behind its centre).
        Returns the (first, last) node numbers pressed, None if none.
        """
        order = np.argsort(column_x_m, kind="stable")
        column_x_m, column_sinkage_m = column_x_m[order], column_sinkage_m[order]
        first, last = self._held(
            math.ceil((column_x_m[0] - self.start_m) / self.spacing_m),
            math.floor((column_x_m[-1] - self.start_m) / self.spacing_m),
        )
        if last < first:
            return None
        nodes_x = self.start_m + self.spacing_m * np.arange(first, last + 1)
        window = self.sinkage_nodes_m[first - self.first_node : last - self.first_node + 1]
        np.maximum(window, np.interp(nodes_x, column_x_m, column_sinkage_m), out=window)
        return first, last

    def commit(self, x0_m: float, x1_m: float, sinkage0_m: float, sinkage1_m: float) -> tuple[int, int] | None:
        """Press the nodes a contact passed over between two step ends.

        The sinkage at each node crossed is interpolated between the two ends;
        a node keeps the deepest sinkage it has seen. Returns the (first, last)
        node numbers pressed, None if none.
        """
        if x1_m < x0_m:
            x0_m, x1_m, sinkage0_m, sinkage1_m = x1_m, x0_m, sinkage1_m, sinkage0_m
        first, last = self._held(
            math.floor((x0_m - self.start_m) / self.spacing_m) + 1, math.floor((x1_m - self.start_m) / self.spacing_m)
        )
        if last < first:
            return None
        nodes_x = self.start_m + self.spacing_m * np.arange(first, last + 1)
        span = x1_m - x0_m
        weight = (nodes_x - x0_m) / span if span > 0 else np.ones_like(nodes_x)
        pressed = sinkage0_m + weight * (sinkage1_m - sinkage0_m)
        window = self.sinkage_nodes_m[first - self.first_node : last - self.first_node + 1]
        np.maximum(window, pressed, out=window)
        return first, last


FIELD_ARRAYS = 5
"""Arrays a snow field holds per node: sinkage, ground, virgin level, z_w and P_w."""
STRIP_EDGE_TOLERANCE_M = 1e-9
"""How far beyond a footprint's edge a strip centre still counts as under it, m (round-off of positions)."""


def footprint_mean_m(strips: Sequence[RutMemory], first: int, last: int) -> np.ndarray:
    """The mean sinkage of strips on one node layout over nodes ``first`` ... ``last``, m, shape (last - first + 1,).

    The first strip plus the mean of the others' differences from it, summed strip after strip: exactly the
    strips' value where they agree (a footprint in one rut or on virgin snow), and the compiled step loop's
    order, so both give the same bits.
    """
    lo, hi = first - strips[0].first_node, last - strips[0].first_node + 1
    base = strips[0].sinkage_nodes_m[lo:hi]
    total = np.zeros(hi - lo)
    for strip in strips[1:]:
        total += strip.sinkage_nodes_m[lo:hi] - base
    return base + total / len(strips)


class SnowField:
    """The snow over a lane as a grid of nodes over (x, y), its state per node as in SCM deformable terrain.

    Nodes lie along the track at x = ``start_m + k spacing_m`` and across it at the
    strip centres ``y_m`` (left +y). Each strip is a ``RutMemory`` on its row of
    the grid (``strips``); the 1-D rut of a single track is the field of one strip.
    A node's state is its virgin snow level, its level now (the virgin level less
    the rut pressed into it) and the largest pressure it has borne, which for
    Wong's plastic law follows from its deepest sinkage by eq. 4
    (p = -P_w ln(1 - z / z_w)).

    A tyre of width b at lateral position y covers the strips whose centres lie in
    [y - b/2, y + b/2]. The point tyre sinks onto the mean rut of those strips (assumption:
    the footprint shares its load over what it covers, compacted or not) and compacts each
    strip from its own level (``TrackRuts.strips_compaction_work_j_per_m2``); the radial
    tyre's square-root rays press columns of the strips, each from its own level
    (``tire.strips_ray_law``; its linear rays press the mean). It presses
    each of them, step by step, at least as deep as its own sinkage and at most
    to the strip's own z_w (where the snow across the footprint is shallower than
    under its centre); the wheels behind it on its track then meet the new mean. Tracks and passes beside,
    across or in old ruts follow from the grid.

    Args:
        scenario: the snow and ground; each strip takes the line ``scenario.at_y`` of its centre (a one-sided bump
            lies under y > 0 for ``left``, y < 0 for ``right``; a 2-D survey gives each line its own).
        start_m, end_m: track extent along x, m.
        half_width_m: the field spans y in [-half_width_m, half_width_m], m.
        strip_width_m: lateral resolution, m.
        spacing_m: node spacing along x, m.
    """

    def __init__(
        self,
        scenario: Scenario,
        start_m: float,
        end_m: float,
        half_width_m: float = 1.5,
        strip_width_m: float = 0.02,
        spacing_m: float = 0.002,
    ) -> None:
        from snowcontact.scenario import MEMORY_BUDGET_BYTES

        check_positive("half_width_m", half_width_m)
        check_positive("strip_width_m", strip_width_m)
        check_positive("spacing_m", spacing_m)
        if not (math.isfinite(start_m) and math.isfinite(end_m) and end_m > start_m):
            raise ParameterError("end_m", end_m, f"a finite end beyond the start {start_m:g} m")
        count = max(round(2 * half_width_m / strip_width_m), 1)
        longest_m = MEMORY_BUDGET_BYTES / (FIELD_ARRAYS * 8 * count / spacing_m)
        if end_m - start_m > longest_m:
            raise ParameterError(
                "end_m",
                f"{end_m:g} (a snow field {end_m - start_m:g} m long)",
                f"a field of at most {longest_m:.4g} m for {count} strips within the "
                f"{MEMORY_BUDGET_BYTES / 1e9:g} GB memory budget",
            )
        self.y_m = -half_width_m + strip_width_m * (np.arange(count) + 0.5)
        self.strip_width_m = float(strip_width_m)
        layout = RutMemory(start_m, end_m, spacing_m)
        self.sinkage_m = np.zeros((count, layout.sinkage_nodes_m.size))
        """The rut pressed into each node, m, shape (strips, nodes): row i is ``strips[i]``'s nodes."""
        self.strips = []
        for row in self.sinkage_m:
            strip = layout.copy()
            strip.sinkage_nodes_m = row  # a view: the strip presses the grid
            self.strips.append(strip)
        self.x_m = layout.x_m
        self.wheels_through = 0
        """Wheels that have run along the lane, each of its tracks counted once (each MuJoCo run on the field counts
        its own): the wheels of a later pass in their ruts are the next ones through (``trailing_resistance_n``)."""
        shape = self.sinkage_m.shape
        self.ground_m, self.initial_level_m = np.empty(shape), np.empty(shape)
        self.max_sinkage_m, self.strength_pa = np.empty(shape), np.empty(shape)
        """Per node: the ground and the virgin snow level (m), and Wong's z_w (m) and P_w (Pa) there."""
        final_gcc = scenario.snow_law.final_density_gcc
        for row, y_m in enumerate(self.y_m):
            along = scenario.at_y(float(y_m))
            depth, density = along.local_snow(self.x_m)
            self.ground_m[row] = along.ground.elevation_m(self.x_m)
            self.initial_level_m[row] = along.snow_top_m(self.x_m)
            self.max_sinkage_m[row] = wong_max_sinkage_m(depth, density, final_gcc)
            self.strength_pa[row] = snow_strength_pa(density)

    @property
    def level_m(self) -> np.ndarray:
        """The snow surface now: the virgin level less the rut, m, shape (strips, nodes)."""
        return self.initial_level_m - self.sinkage_m

    @property
    def max_pressure_pa(self) -> np.ndarray:
        """The largest pressure each node has borne, Pa, shape (strips, nodes): eq. 4 at its deepest sinkage; inf
        where a node is compacted to its z_w (shallower snow beside a deeper track's tyre), which Wong's law
        reaches at no finite pressure."""
        snowy = self.max_sinkage_m > 0.0
        fraction = np.where(snowy, self.sinkage_m / np.where(snowy, self.max_sinkage_m, 1.0), 0.0)
        with np.errstate(divide="ignore"):
            return np.where(snowy, -self.strength_pa * np.log1p(-fraction), 0.0)

    def rows_under(self, y_m: float, tire_width_m: float) -> slice:
        """The strips (rows of the grid, consecutive) a tyre of this width at lateral position y covers."""
        if not math.isfinite(y_m):
            raise ParameterError("lateral_offset_m", y_m, "a finite lateral position, m")
        half_m = self.y_m[-1] + self.strip_width_m / 2
        if abs(y_m) + tire_width_m / 2 > half_m + STRIP_EDGE_TOLERANCE_M:
            limit_m = half_m - tire_width_m / 2
            raise ParameterError(
                "lateral_offset_m", y_m, f"a track within the snow field: |y| <= {limit_m:.4g} m for this tyre"
            )
        # A strip centre on the footprint's edge is under it, whatever the round-off of its position.
        covered = np.flatnonzero(np.abs(self.y_m - y_m) <= tire_width_m / 2 + STRIP_EDGE_TOLERANCE_M)
        if covered.size == 0:
            raise ParameterError(
                "strip_width_m",
                self.strip_width_m,
                f"at most the tyre width {tire_width_m:g} m (a footprint covers a strip)",
            )
        return slice(int(covered[0]), int(covered[-1]) + 1)

    def strips_under(self, y_m: float, tire_width_m: float) -> list[RutMemory]:
        """The strips a tyre of this width at lateral position y covers."""
        return self.strips[self.rows_under(y_m, tire_width_m)]

    def track(self, y_m: float, tire_width_m: float) -> RutMemory:
        """The rut a tyre at lateral position y meets: a RutMemory holding its footprint's mean."""
        covered = self.strips_under(y_m, tire_width_m)
        track = covered[0].copy()
        track.sinkage_nodes_m[:] = footprint_mean_m(covered, 0, track.sinkage_nodes_m.size - 1)
        return track

    def press(self, y_m: float, tire_width_m: float, rut: RutMemory) -> None:
        """After a pass that kept one rut along its run (the analytic quarter-car): every strip it covered keeps
        the deeper of its own rut and the pass's."""
        for strip in self.strips_under(y_m, tire_width_m):
            np.maximum(strip.sinkage_nodes_m, rut.sinkage_nodes_m, out=strip.sinkage_nodes_m)
