"""The analytic quarter-car of report section 3, rigid or on snow.

Two masses: body m_s on the suspension spring k_s and damper c_s, wheel m_u on
the tyre spring. The tyre force comes from ``snow.contact_law`` (rigid ground is
snow of depth 0). Integration is classical fixed-step RK4: the ground is known
in advance at every stage (constant speed), the rut memory is committed once per
completed step, and the same scheme is what MuJoCo's RK4 does.
"""

from __future__ import annotations

import math

import numpy as np

from snowcontact.errors import MAX_PLAUSIBLE_ACCEL_MPS2, ParameterError, SimulationDiverged, check_physical
from snowcontact.params import HMMWV_WHEEL_TORQUE_LIMIT_NM, STANDARD_GRAVITY_MPS2
from snowcontact.result import Result
from snowcontact.scenario import Scenario
from snowcontact.snow import RutMemory, SnowCover, WongSnowLaw, local_contact_law
from snowcontact.tire import (
    radial_tire,
    rolling_resistance_n,
    static_deflection_m,
    static_stiffness_n_per_m,
    traction_limit_n,
)
from snowcontact.vehicles import VehicleCorner


def state_space(corner: VehicleCorner) -> tuple[np.ndarray, np.ndarray]:
    """Report eq. 1: (A, B) for x = [z_s, z_u, v_s, v_u] about static equilibrium, u = z_r.

    Outputs: ``C = A[2:3]`` and ``D = B[2:3]`` give body acceleration.
    """
    k_s, c_s = corner.spring_stiffness_n_per_m, corner.damping_n_s_per_m
    k_u = corner.tire_stiffness_n_per_m
    m_s, m_u = corner.sprung_mass_kg, corner.unsprung_mass_kg
    a = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [-k_s / m_s, k_s / m_s, -c_s / m_s, c_s / m_s],
            [k_s / m_u, -(k_u + k_s) / m_u, c_s / m_u, -c_s / m_u],
        ]
    )
    b = np.array([[0.0], [0.0], [0.0], [k_u / m_u]])
    return a, b


def _result(scenario: Scenario, time_s: np.ndarray, surface_m: np.ndarray, outputs: np.ndarray) -> Result:
    """The run's ``Result`` from its outputs (rows: steps; columns: force, sinkage, z_s, z_u, a_s, a_u)."""
    x_m = scenario.speed_mps * time_s
    wheel = {
        "x_m": x_m,
        "ground_m": scenario.ground.elevation_m(x_m),
        "surface_m": surface_m - outputs[:, 1],
        "normal_force_n": outputs[:, 0],
        "sinkage_m": outputs[:, 1],
        "wheel_z_m": outputs[:, 3],
        "wheel_accel_mps2": outputs[:, 5],
    }
    body = {"body_z_m": outputs[:, 2], "body_accel_mps2": outputs[:, 4]}
    return Result("quarter", time_s, x_m, {"front": wheel}, body, scenario)


class _QuarterCarDynamics:
    """Right-hand side of the quarter-car with its contact law.

    Parameters are floats for one scenario or arrays of shape (scenarios,) for
    a batch; ``contact(overlap, rut, snow)`` returns (normal force, sinkage) for
    the local snow constants ``snow = (z_w, kappa, ln(kappa z_w))``.
    """

    def __init__(self, corners: list[VehicleCorner], contact) -> None:
        def column(values):
            return values[0] if len(corners) == 1 else np.array(values, dtype=float)

        self.k_s = column([c.spring_stiffness_n_per_m for c in corners])
        self.c_s = column([c.damping_n_s_per_m for c in corners])
        self.m_s = column([c.sprung_mass_kg for c in corners])
        self.m_u = column([c.unsprung_mass_kg for c in corners])
        self.tire_radius_m = column([c.tire_radius_m for c in corners])
        self.ride_height_m = column([c.ride_height_m for c in corners])
        self.contact = contact

    @classmethod
    def of(cls, scenario: Scenario) -> _QuarterCarDynamics:
        tire_k, unilateral = scenario.corner.tire_stiffness_n_per_m, scenario.unilateral

        def contact(overlap, rut, snow):
            force, sinkage = local_contact_law(overlap, rut, snow, tire_k, unilateral)
            return float(force), float(sinkage)  # Python floats keep the scalar loop fast

        return cls([scenario.corner], contact)

    def suspension_force_n(self, z_s, z_u, v_s, v_u):
        """Force on the body, up; equal to the body weight at static equilibrium."""
        stretch = z_u - z_s + self.ride_height_m
        return self.k_s * stretch + self.m_s * STANDARD_GRAVITY_MPS2 + self.c_s * (v_u - v_s)

    def derivative(self, state, site, rut_m):
        """(d state / dt, normal force, sinkage) for state [z_s, z_u, v_s, v_u] at a track ``site``.

        ``site`` is (virgin surface, z_w, kappa, ln(kappa z_w)) there.
        """
        z_s, z_u, v_s, v_u = state
        surface_m, *snow = site
        force, sinkage = self.contact(surface_m - (z_u - self.tire_radius_m), rut_m, snow)
        suspension = self.suspension_force_n(z_s, z_u, v_s, v_u)
        a_s = suspension / self.m_s - STANDARD_GRAVITY_MPS2
        a_u = (force - suspension) / self.m_u - STANDARD_GRAVITY_MPS2
        return (v_s, v_u, a_s, a_u), force, sinkage


def _sites(scenario: Scenario, x_m: np.ndarray) -> np.ndarray:
    """Rows (surface, z_w, kappa, log) of the track at each x: shape (len(x), 4)."""
    track = scenario.track(x_m)
    return np.column_stack(
        [track.virgin_surface_m, track.max_sinkage_m, track.kappa_per_m, track.log_kappa_max_sinkage]
    )


def static_overlap_m(law: WongSnowLaw, corner: VehicleCorner, rut_m: float = 0.0) -> float:
    """Tyre overlap with the virgin surface at rest: report eq. 3 with snow."""
    virgin = float(law.overlap_at_pressure_m(corner.static_ground_pressure_pa))
    return max(virgin, rut_m + corner.static_tire_deflection_m)


PROGRESS_EVERY_STEPS = 5000
"""How often a step loop reports its progress."""


def simulate_quarter_car(scenario: Scenario, rut: RutMemory | None = None, progress=None) -> Result:
    """Run the analytic quarter-car over a scenario.

    Args:
        scenario: the run.
        rut: plastic rut memory to read and press (for multi-pass runs); a fresh
            one is made for plastic snow when None. Ignored for elastic snow.
        progress: ``progress(steps_done, steps)`` is called now and then, or None.

    Raises:
        SimulationDiverged: a state or force stopped being finite.
    """
    corner = scenario.corner
    if scenario.snow.memory == "plastic" and rut is None:
        rut = RutMemory(0.0, scenario.distance_m)
    elif scenario.snow.memory == "elastic":
        rut = None
    dynamics = _QuarterCarDynamics.of(scenario)
    dt, steps, speed = scenario.dt_s, scenario.step_count, scenario.speed_mps

    time_s = dt * np.arange(steps + 1)
    half_time_s = time_s[:-1] + dt / 2
    sites = _sites(scenario, speed * time_s)
    site_at_step, site_at_half = sites.tolist(), _sites(scenario, speed * half_time_s).tolist()

    def rut_at(time: float) -> float:
        return 0.0 if rut is None else rut.sinkage_m(speed * time)

    overlap0 = static_overlap_m(scenario.snow_law_at(0.0), corner, rut_at(0.0))
    z_u = site_at_step[0][0] + corner.tire_radius_m - overlap0
    state = (z_u + corner.ride_height_m, z_u, 0.0, 0.0)

    outputs = np.empty((steps + 1, 6))  # force, sinkage, z_s, z_u, a_s, a_u
    rate, force, sinkage = dynamics.derivative(state, site_at_step[0], rut_at(0.0))
    for step in range(steps):
        if progress is not None and step % PROGRESS_EVERY_STEPS == 0:
            progress(step, steps)
        outputs[step] = (force, sinkage, state[0], state[1], rate[2], rate[3])
        t = time_s[step]
        half, h = site_at_half[step], dt / 2
        rut_half, rut_end = rut_at(t + h), rut_at(t + dt)
        k1 = rate
        k2, _, _ = dynamics.derivative(_advance(state, k1, h), half, rut_half)
        k3, _, _ = dynamics.derivative(_advance(state, k2, h), half, rut_half)
        k4, _, _ = dynamics.derivative(_advance(state, k3, dt), site_at_step[step + 1], rut_end)
        state = tuple(s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True))
        new_rate, new_force, new_sinkage = dynamics.derivative(state, site_at_step[step + 1], rut_end)
        if not all(math.isfinite(v) for v in (*state, new_force)) or abs(new_rate[2]) > MAX_PLAUSIBLE_ACCEL_MPS2:
            raise SimulationDiverged(t + dt, step + 1, "quarter-car state (z_s, z_u, v_s, v_u)", state)
        if rut is not None:
            rut.commit(speed * t, speed * (t + dt), sinkage, new_sinkage)
        rate, force, sinkage = new_rate, new_force, new_sinkage
    outputs[steps] = (force, sinkage, state[0], state[1], rate[2], rate[3])

    check_physical(
        time_s,
        {
            "normal_force_n": outputs[:, 0],
            "sinkage_m": outputs[:, 1],
            "body_accel_mps2": outputs[:, 4],
            "wheel_accel_mps2": outputs[:, 5],
        },
        float(sites[:, 1].max()),  # the deepest z_w on the track this run met
        scenario.unilateral,
    )
    return _result(scenario, time_s, sites[:, 0], outputs)


def _advance(state, rate, h):
    return tuple(s + h * r for s, r in zip(state, rate, strict=True))


def simulate_quarter_car_batch(scenarios: list[Scenario]) -> list[Result]:
    """Many elastic-snow scenarios at once: the same RK4 on arrays of shape (scenarios,).

    Scenarios may differ in vehicle, ground, snow, speed and length but share
    ``dt_s``; each result is cut to its own length and equals the one of
    ``simulate_quarter_car`` to round-off.
    """
    if not scenarios:
        return []
    dt = scenarios[0].dt_s
    for scenario in scenarios:
        if scenario.dt_s != dt:
            raise ParameterError("dt_s", scenario.dt_s, f"the batch's common dt_s = {dt}")
        if scenario.snow.memory != "elastic":
            raise ParameterError("snow_memory", scenario.snow.memory, "elastic in a batch (ruts need one run each)")
    steps = np.array([s.step_count for s in scenarios])
    total = int(steps.max())
    time_s = dt * np.arange(total + 1)

    corners = [s.corner for s in scenarios]
    k_u = np.array([c.tire_stiffness_n_per_m for c in corners])
    unilateral = np.array([s.unilateral for s in scenarios])

    def contact(overlap, rut, snow):
        return local_contact_law(overlap, rut, snow, k_u, unilateral)

    dynamics = _QuarterCarDynamics(corners, contact)

    # Track sites (surface, z_w, kappa, log) at every step and half step, held past a scenario's end.
    site_at_step = np.empty((total + 1, 4, len(scenarios)))
    site_at_half = np.empty((total, 4, len(scenarios)))
    for i, scenario in enumerate(scenarios):
        t_step = np.minimum(time_s, steps[i] * dt)
        t_half = np.minimum(time_s[:-1] + dt / 2, steps[i] * dt)
        site_at_step[:, :, i] = _sites(scenario, scenario.speed_mps * t_step)
        site_at_half[:, :, i] = _sites(scenario, scenario.speed_mps * t_half)

    overlap0 = np.array([static_overlap_m(s.snow_law_at(0.0), s.corner) for s in scenarios])
    z_u = site_at_step[0, 0] + dynamics.tire_radius_m - overlap0
    state = (z_u + dynamics.ride_height_m, z_u, np.zeros_like(z_u), np.zeros_like(z_u))
    outputs = np.empty((total + 1, 6, len(scenarios)))
    rate, force, sinkage = dynamics.derivative(state, site_at_step[0], 0.0)
    h = dt / 2
    for step in range(total):
        outputs[step] = (force, sinkage, state[0], state[1], rate[2], rate[3])
        k1 = rate
        k2, _, _ = dynamics.derivative(_advance(state, k1, h), site_at_half[step], 0.0)
        k3, _, _ = dynamics.derivative(_advance(state, k2, h), site_at_half[step], 0.0)
        k4, _, _ = dynamics.derivative(_advance(state, k3, dt), site_at_step[step + 1], 0.0)
        state = tuple(s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True))
        rate, force, sinkage = dynamics.derivative(state, site_at_step[step + 1], 0.0)
        if not np.all(np.isfinite(force)):
            bad = int(np.argmax(~np.isfinite(force)))
            raise SimulationDiverged(time_s[step + 1], step + 1, f"batch scenario {bad} normal force", float("nan"))
    outputs[total] = (force, sinkage, state[0], state[1], rate[2], rate[3])

    results = []
    for i, scenario in enumerate(scenarios):
        n = steps[i] + 1
        check_physical(
            time_s[:n],
            {"normal_force_n": outputs[:n, 0, i], "sinkage_m": outputs[:n, 1, i], "body_accel_mps2": outputs[:n, 4, i]},
            float(site_at_step[:n, 1, i].max()),
            bool(unilateral[i]),
        )
        results.append(_result(scenario, time_s[:n], site_at_step[:n, 0, i], outputs[:n, :, i]))
    return results


def describe_corner(corner: VehicleCorner, snow: SnowCover) -> list[tuple[str, str]]:
    """(quantity, value with unit) rows of a corner's derived quantities on this snow."""
    law = WongSnowLaw.for_corner(snow, corner)
    eigenvalues = np.linalg.eigvals(state_space(corner)[0])
    modes = sorted({round(abs(v.imag) / (2 * math.pi), 6) for v in eigenvalues if v.imag > 0})
    damping = sorted(-v.real / abs(v) for v in eigenvalues if v.imag > 0)
    pressure_pa = corner.static_ground_pressure_pa
    resistance_n = float(law.compaction_resistance_n(law.sinkage_at_pressure_m(pressure_pa), corner.tire_width_m))
    return [
        ("sprung mass m_s", f"{corner.sprung_mass_kg:.1f} kg"),
        ("unsprung mass m_u", f"{corner.unsprung_mass_kg:.1f} kg"),
        ("static wheel load", f"{corner.static_load_n:.0f} N"),
        ("body frequency sqrt(k_s/m_s)/2pi", f"{corner.sprung_frequency_hz:.3f} Hz"),
        ("wheel frequency sqrt(k_u/m_u)/2pi", f"{corner.unsprung_frequency_hz:.3f} Hz"),
        ("coupled damped modes (eq. 1 eigenvalues)", ", ".join(f"{f:.3f} Hz" for f in modes)),
        ("coupled modal damping ratios", ", ".join(f"{z:.3f}" for z in damping)),
        ("body damping ratio c_s/(2 sqrt(k_s m_s))", f"{corner.body_damping_ratio:.3f}"),
        ("wheel-hop damping ratio c_s/(2 sqrt((k_s+k_u) m_u))", f"{corner.wheel_hop_damping_ratio:.3f}"),
        ("static tyre deflection (m_s+m_u) g / k_u", f"{corner.static_tire_deflection_m * 100:.2f} cm"),
        ("contact area A_c", f"{corner.contact_area_m2:.4f} m^2"),
        ("static ground pressure", f"{pressure_pa / 1e3:.2f} kPa"),
        (
            "snow",
            f"{snow.depth_m:g} m at {snow.density_gcc:g} g/cm^3, {snow.final_density} final density "
            f"{snow.effective_final_density_gcc(corner.tire_width_m, pressure_pa):.4g} g/cm^3",
        ),
        ("snow strength P_w = C_r rho_0", f"{law.strength_pa / 1e3:.3f} kPa"),
        ("max sinkage z_w", f"{law.max_sinkage_m * 100:.2f} cm"),
        ("static sinkage", f"{float(law.sinkage_at_pressure_m(pressure_pa)) * 100:.2f} cm"),
        (
            "compaction resistance at static sinkage, b P_w z_w (1 - u + u ln u)",
            f"{resistance_n:.0f} N per wheel ({resistance_n / corner.static_load_n:.3f} of its load)",
        ),
        *_tire_rows(corner, snow),
    ]


def _tire_rows(corner: VehicleCorner, snow: SnowCover) -> list[tuple[str, str]]:
    """The radial tyre's calibration and the limits along the track (MuJoCo models)."""
    radial = radial_tire(corner)
    deflection_m = static_deflection_m(radial, corner.static_load_n)
    stiffness = static_stiffness_n_per_m(radial, corner.static_load_n)
    spacing_deg = math.degrees(radial.angle_rad[1] - radial.angle_rad[0])
    traction_n = float(traction_limit_n(corner.static_load_n, corner.contact_area_m2, not snow.is_bare))
    return [
        (
            "radial tyre (MuJoCo models)",
            f"{radial.ray_count} rays {spacing_deg:.3g} deg apart over the lower half, "
            f"{radial.stiffness_n_per_m[0]:.0f} N/m each",
        ),
        (
            "radial tyre static stiffness at the static load (calibrated to k_u)",
            f"{stiffness / 1e3:.2f} kN/m (k_u {corner.tire_stiffness_n_per_m / 1e3:.2f} kN/m), "
            f"static deflection {deflection_m * 100:.2f} cm",
        ),
        ("traction limit at the static load", f"{traction_n:.0f} N ({traction_n / corner.static_load_n:.3f} of it)"),
        ("rolling resistance at the static load", f"{float(rolling_resistance_n(corner.static_load_n)):.0f} N"),
        ("drive torque limit per wheel", f"{HMMWV_WHEEL_TORQUE_LIMIT_NM:.0f} N m"),
    ]
