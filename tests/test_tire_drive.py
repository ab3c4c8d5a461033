"""Beyond vertical-only: the radial tyre, the reaction along the normal, the driven vehicle (issue 10).

Each test asserts physics: a calibration against k_u, reductions to the point
model, agreement with native MuJoCo contact where both models stand for the same
tyre, force balance against Bekker's closed form, and the stuck/crossed outcome.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import root_scalar

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.multibody.contact import WongContact
from snowcontact.multibody.prepare import _static_height_m
from snowcontact.params import ROLLING_RESISTANCE_COEFFICIENT, SNOW_COHESION_PA, SNOW_FRICTION_ANGLE_DEG
from snowcontact.runs import simulate
from snowcontact.snow import RutMemory, local_contact_law
from snowcontact.tire import (
    flat_load_n,
    point_tire,
    radial_tire,
    ray_spring_energy_j,
    static_deflection_m,
    static_stiffness_n_per_m,
)

HMMWV = vehicle("hmmwv")
RADIAL_CONSTANT_SPEED = VehicleSetup("radial", "normal", "constant-speed")
REPORT = VehicleSetup.as_in_report()


@pytest.mark.parametrize("law", ["square-root", "linear"])
def test_radial_tyre_static_stiffness_is_k_u(law):
    tire = radial_tire(HMMWV, law=law)
    stiffness = static_stiffness_n_per_m(tire, HMMWV.static_load_n)
    assert stiffness == pytest.approx(HMMWV.tire_stiffness_n_per_m, rel=0.01)
    # Independent check: the least-squares slope of the load-deflection curve over +-3 mm around the static load.
    deflection = static_deflection_m(tire, HMMWV.static_load_n)
    deflections = deflection + np.linspace(-3e-3, 3e-3, 61)
    slope = np.polyfit(deflections, [flat_load_n(tire, d) for d in deflections], 1)[0]
    assert slope == pytest.approx(HMMWV.tire_stiffness_n_per_m, rel=0.01)


def test_the_square_root_ray_law_makes_the_tyre_as_stiff_as_a_tyre_over_its_loads():
    """A pneumatic tyre's vertical stiffness is close to constant over its loads. Measured on the load-deflection
    curve (least squares over +-2 mm) at half, once and twice the static load: k_u within 4 % with the
    square-root law. The linear law's load grows as deflection^1.5, hand: its stiffness scales as the square root
    of the load, 0.71 and 1.41 of k_u at half and twice the static load (discrete rays: 0.79 and 1.26), and it
    deflects 1.5 times the point tyre's W / k_u."""
    stiffness = {}
    for law in ("square-root", "linear"):
        tire = radial_tire(HMMWV, law=law)
        for factor in (0.5, 1.0, 2.0):
            deflection = static_deflection_m(tire, factor * HMMWV.static_load_n)
            deflections = deflection + np.linspace(-2e-3, 2e-3, 41)
            slope = np.polyfit(deflections, [flat_load_n(tire, d) for d in deflections], 1)[0]
            stiffness[law, factor] = slope / HMMWV.tire_stiffness_n_per_m
    for factor in (0.5, 1.0, 2.0):
        assert stiffness["square-root", factor] == pytest.approx(1.0, abs=0.04), factor
    assert stiffness["linear", 0.5] == pytest.approx(0.79, abs=0.02)
    assert stiffness["linear", 2.0] == pytest.approx(1.26, abs=0.02)
    linear = radial_tire(HMMWV, law="linear")
    assert static_deflection_m(linear, HMMWV.static_load_n) == pytest.approx(
        1.5 * HMMWV.static_tire_deflection_m, rel=0.05
    )
    square_root = radial_tire(HMMWV)
    assert static_deflection_m(square_root, HMMWV.static_load_n) == pytest.approx(
        HMMWV.static_tire_deflection_m, rel=0.1
    )


def test_one_ray_is_the_point_tyre():
    one = radial_tire(HMMWV, ray_count=1)
    point = point_tire(HMMWV)
    for name in ("angle_rad", "stiffness_n_per_m", "column_area_m2"):
        assert np.array_equal(getattr(one, name), getattr(point, name))


@pytest.mark.parametrize(
    ("depth_m", "memory", "drive", "model", "backend"),
    [
        (0.0, "elastic", "constant-speed", "half-mujoco", "python"),
        (0.145, "elastic", "constant-speed", "half-mujoco", "python"),
        # The driven wheels on plastic snow: the reference on one wheel (a half car's run takes it a minute), the
        # plugin with the rear wheel in the front's rut.
        (0.145, "plastic", "torque", "quarter-mujoco", "python"),
        (0.145, "plastic", "torque", "half-mujoco", "compiled"),
    ],
)
def test_a_one_ray_radial_tyre_runs_as_the_point_tyre_bit_for_bit(depth_m, memory, drive, model, backend):
    scenario = obstacle_scenario(
        HMMWV, "bump1", snow=SnowCover(depth_m, memory=memory), profile="point", run_up_m=1.0, run_out_m=1.0
    )
    one_ray = VehicleSetup("radial", "normal", drive, ray_count=1)
    point = VehicleSetup("point", "vertical", drive)
    runs = [simulate(scenario, model, setup=s, backend=backend) for s in (one_ray, point)]
    for wheel in runs[1].wheels:
        for name in ("normal_force_n", "sinkage_m", "wheel_z_m", "longitudinal_force_n", "motion_resistance_n"):
            assert np.array_equal(runs[0].wheels[wheel][name], runs[1].wheels[wheel][name]), (wheel, name)


def test_point_vertical_contact_is_the_report_law_bit_for_bit():
    """The ray formulation of the report's tyre gives what the previous contact law gave, to the last bit."""
    scenario = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145), run_up_m=1.0, run_out_m=1.0)
    contact = WongContact(scenario, VehicleSetup.as_in_report(), np.array([1]), None, -1.0, scenario.distance_m + 1)
    rng = np.random.default_rng(0)
    x = rng.uniform(0.0, scenario.distance_m, 500)
    window = contact.window
    z = window.surface_m(x) + HMMWV.tire_radius_m - rng.uniform(-0.01, 0.12, 500)
    forces = contact.evaluate(x[:, None], z[:, None])
    snow = tuple(
        np.interp(x, window.surface_x_m, v)
        for v in (window.track.max_sinkage_m, window.track.kappa_per_m, window.track.log_kappa_max_sinkage)
    )
    overlap = window.surface_m(x) - (z - HMMWV.tire_radius_m)
    force, sinkage = local_contact_law(overlap, np.zeros_like(x), snow, HMMWV.tire_stiffness_n_per_m, True)
    assert np.array_equal(forces.fz_n[:, 0], force)
    assert np.array_equal(forces.sinkage_m[:, 0], sinkage)
    assert not np.any(forces.fx_n)


def test_normal_force_on_a_slope_leans_back_and_its_vertical_part_is_cos_squared():
    """On a slope of angle theta the point tyre's reaction is k delta cos(theta) along the normal (hand derivation)."""
    scenario = obstacle_scenario(HMMWV, "bump3", profile="point", run_up_m=1.0, run_out_m=1.0)
    vertical = WongContact(scenario, VehicleSetup.as_in_report(), np.array([1]), None, -1.0, 4.0)
    normal = WongContact(scenario, VehicleSetup("point", "normal", "constant-speed"), np.array([1]), None, -1.0, 4.0)
    x = np.array([scenario.ground.leading_edge_m + 0.15])  # on the rising face
    slope = float(np.interp(x[0], normal.window.surface_x_m, normal.window.surface_slope))
    theta = math.atan(slope)
    z = normal.window.surface_m(x) + HMMWV.tire_radius_m - 0.02
    a, b = vertical.evaluate(x, z), normal.evaluate(x, z)
    assert theta > 0.1
    assert b.fz_n[0] == pytest.approx(a.fz_n[0] * math.cos(theta) ** 2, rel=1e-12)
    assert b.normal_force_n[0] == pytest.approx(a.fz_n[0] * math.cos(theta), rel=1e-12)
    assert math.degrees(math.atan2(-b.fx_n[0], b.fz_n[0])) == pytest.approx(math.degrees(theta), abs=1e-9)


@pytest.mark.parametrize(("depth_m", "density_gcc"), [(0.145, 0.25), (0.6, 0.1)])
def test_radial_static_height_newton_and_its_bracketing_fallback_agree(depth_m, density_gcc, monkeypatch):
    """The static start's Newton solve and the brentq it falls back on (here forced by a first guess with the
    wheel in the air, where the force's derivative is zero) find the same height, each carrying the load."""
    import snowcontact.multibody.prepare as prepare

    scenario = obstacle_scenario(HMMWV, "flat", snow=SnowCover(depth_m, density_gcc, memory="elastic"), profile="point")
    contact = WongContact(scenario, RADIAL_CONSTANT_SPEED, np.array([1]), None, -2.0, scenario.distance_m + 2)
    x = np.array([3.0])
    newton_z = _static_height_m(contact, x, 0, HMMWV)
    monkeypatch.setattr(prepare, "static_overlap_m", lambda *_: -0.5)
    bracketed_z = _static_height_m(contact, x, 0, HMMWV)
    assert newton_z == pytest.approx(bracketed_z, abs=1e-10)
    for z in (newton_z, bracketed_z):
        assert contact.evaluate(x, np.array([z])).fz_n[0] == pytest.approx(HMMWV.static_load_n, rel=1e-9)


def test_a_kept_static_height_is_the_solve_of_the_same_inputs_and_only_of_them(monkeypatch):
    """A start solved once is taken again by a run whose contact reads the same (another speed) and is the
    height a fresh solve gives, bit for bit; a contact that reads anything else (a rut pressed under the
    start, a snow field's strips of the same mean) is solved anew."""
    import snowcontact.multibody.prepare as prepare

    monkeypatch.setattr(prepare, "_kept_statics", {})
    snow = SnowCover(0.145, 0.25, memory="elastic")

    def contact_at(speed_kmh: float, rut=None) -> WongContact:
        scenario = obstacle_scenario(HMMWV, "flat", snow=snow, profile="point", speed_kmh=speed_kmh)
        return WongContact(scenario, RADIAL_CONSTANT_SPEED, np.array([1]), rut, -2.0, scenario.distance_m + 2)

    x = np.array([3.0])
    first = _static_height_m(contact_at(8.0), x, 0, HMMWV)
    solves = []
    monkeypatch.setattr(prepare, "root_scalar", lambda *a, **k: solves.append(1) or root_scalar(*a, **k))
    assert _static_height_m(contact_at(16.0), x, 0, HMMWV) == first
    assert not solves
    monkeypatch.setattr(prepare, "_kept_statics", {})
    assert _static_height_m(contact_at(16.0), x, 0, HMMWV) == first  # solved afresh: the same bits
    rutted = contact_at(16.0, RutMemory(-2.0, 30.0))
    rutted.ruts.rut.commit(2.5, 3.5, 0.02, 0.02)
    deeper = _static_height_m(rutted, x, 0, HMMWV)
    assert len(solves) == 2
    assert deeper < first
    # On a snow field the square-root rays read the strips themselves: two fields of one mean rut differ.
    heights = []
    for levels_m in ([0.0, 0.06], [0.03, 0.03]):
        on_field = contact_at(16.0, RutMemory(-2.0, 30.0))
        on_field.ruts.rut.sinkage_nodes_m[:] = np.mean(levels_m)
        on_field.ruts.field_strips = [RutMemory(-2.0, 30.0) for _ in levels_m]
        for strip, level_m in zip(on_field.ruts.field_strips, levels_m, strict=True):
            strip.sinkage_nodes_m[:] = level_m
        caps_shape = (len(levels_m), on_field.ruts.rut.sinkage_nodes_m.size)  # each strip's z_w, the track's
        on_field.ruts.field_caps_m = np.full(caps_shape, on_field.scenario.snow_law.max_sinkage_m)
        heights.append(_static_height_m(on_field, x, 0, HMMWV))
        assert on_field.evaluate(x, np.array(heights[-1:])).fz_n[0] == pytest.approx(HMMWV.static_load_n, rel=1e-9)
    assert len(solves) == 4 and heights[0] != heights[1]


def test_a_kept_static_sinkage_is_a_fresh_evaluation_at_the_kept_height(monkeypatch):
    """The run-in's static sinkage (``_static_height_m(..., sinkage=True)``) is ``evaluate``'s at the height, bit
    for bit, whether the height was solved by that call or kept from one before; a digest handed in (a track's
    wheels share it) keys the same entry as the contact's own."""
    import snowcontact.multibody.prepare as prepare

    monkeypatch.setattr(prepare, "_kept_statics", {})
    scenario = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, 0.25, memory="plastic"), profile="point")
    contact = WongContact(scenario, RADIAL_CONSTANT_SPEED, np.array([1]), None, -2.0, scenario.distance_m + 2)
    x = np.array([3.0])
    height = _static_height_m(contact, x, 0, HMMWV, digest=contact.inputs_digest())
    kept_height, sinkage = _static_height_m(contact, x, 0, HMMWV, sinkage=True)
    assert kept_height == height and len(prepare._kept_statics) == 1
    assert sinkage == contact.evaluate(x, np.array([height])).sinkage_m[0]
    assert 0.0 < sinkage < scenario.snow_law.max_sinkage_m
    monkeypatch.setattr(prepare, "_kept_statics", {})
    assert _static_height_m(contact, x, 0, HMMWV, sinkage=True) == (height, sinkage)  # solved with it: the same


@pytest.mark.parametrize(("depth_m", "density_gcc"), [(0.145, 0.25), (0.3, 0.25), (0.145, 0.15), (0.6, 0.25)])
def test_radial_static_sinkage_is_the_point_law_of_the_same_area(depth_m, density_gcc):
    """The deepest column of the radial tyre at rest on snow sinks as the point law under the same load on the
    area the radial tyre stands on (its footprint on rigid ground), over CRREL's tested densities. (Its pressure
    is not uniform: at 0.4 g/cm^3, far from z_w, the centre sinks 3 % deeper.)"""
    scenario = obstacle_scenario(HMMWV, "flat", snow=SnowCover(depth_m, density_gcc, memory="elastic"), profile="point")
    contact = WongContact(scenario, RADIAL_CONSTANT_SPEED, np.array([1]), None, -2.0, scenario.distance_m + 2)
    x = np.array([3.0])
    z = _static_height_m(contact, x, 0, HMMWV)
    forces = contact.evaluate(x, np.array([z]))
    assert forces.fz_n[0] == pytest.approx(HMMWV.static_load_n, rel=1e-9)
    tire = contact.tire
    deflection = static_deflection_m(tire, HMMWV.static_load_n)
    on_rigid = deflection - tire.radius_m * (1.0 - np.cos(tire.angle_rad)) > 0.0
    area_m2 = float(np.sum(tire.column_area_m2[on_rigid]))
    point_sinkage = float(scenario.snow_law.sinkage_at_pressure_m(HMMWV.static_load_n / area_m2))
    assert forces.sinkage_m[0] == pytest.approx(point_sinkage, rel=0.02)


def _square_root_rays(count: int, seed: int, rate_scale: float = 1.0):
    """``count`` square-root rays in 14.5 cm of snow (the rate, times ``rate_scale``, and the column of the HMMWV
    tyre's ray straight down): random overlaps and incidences, (overlap, g, K, a P_w, z_w)."""
    tire = radial_tire(HMMWV, law="square-root")
    rng = np.random.default_rng(seed)
    law = obstacle_scenario(HMMWV, "flat", snow=SnowCover(0.145, 0.25)).snow_law
    overlap = rng.uniform(0.002, 0.07, count)
    incidence = rng.uniform(0.5, 1.0, count)
    down = tire.ray_count // 2
    axial_rate = np.full(count, rate_scale * tire.stiffness_n_per_m[down])
    strength = np.full(count, tire.column_area_m2[down] * law.strength_pa)
    return overlap, incidence, axial_rate, strength, np.full(count, law.max_sinkage_m)


def test_one_strip_is_the_rut_and_strips_at_one_level_are_one_strip():
    """The strips' law with one strip is the square-root law over its rut (the virgin law's root where deeper,
    else the rut); any number of strips at one level is that strip."""
    from snowcontact.tire import square_root_ray_law, strips_ray_law

    overlap, incidence, axial_rate, strength, max_sinkage = _square_root_rays(400, 1)
    rut = np.random.default_rng(2).uniform(0.0, 0.06, overlap.size)
    virgin_t = square_root_ray_law(overlap, incidence, axial_rate, strength, max_sinkage)
    expected = np.maximum(-max_sinkage * np.expm1(virgin_t), rut)
    for strips in (1, 7):
        sinkage, _, share, _ = strips_ray_law(
            overlap, incidence, axial_rate, strength, max_sinkage, np.tile(rut, (strips, 1))
        )
        np.testing.assert_allclose(sinkage, expected, rtol=1e-12, atol=1e-15)
        assert np.all(share == 1.0)


def test_a_column_over_strips_stops_where_the_ray_balances_the_strips_it_reaches():
    """Over 9 strips at their own levels: between two levels the ray's force is the Wong pressure of the share
    of strips reached (the column reaches a strip at its level or below); held at a level, it lies between
    the pressures of the shares either side of it, where the strips at that level are not and are reached.
    (Rays a hundredth as stiff as the tyre's, which meet a level within a tenth of a micrometre: these stand
    on the levels often.)"""
    from snowcontact.tire import root_gain, strips_ray_law

    overlap, incidence, axial_rate, strength, max_sinkage = _square_root_rays(300, 3, rate_scale=1e-2)
    levels = np.random.default_rng(4).uniform(0.0, 0.06, (9, overlap.size))
    levels[::4] = 0.0  # virgin strips among them
    sinkage, t, share, holder = strips_ray_law(overlap, incidence, axial_rate, strength, max_sinkage, levels)
    ray_n = axial_rate * root_gain(np.maximum(overlap - sinkage, 0.0) / incidence)
    column_n = -strength * np.log1p(-sinkage / max_sinkage)  # all strips reached
    interior, held = holder < 0, holder >= 0
    assert interior.sum() > 30 and held.sum() > 30
    np.testing.assert_allclose(-(max_sinkage * np.expm1(t))[interior], sinkage[interior], rtol=1e-12)
    np.testing.assert_allclose(share, np.mean(levels <= sinkage, axis=0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ray_n[interior], (share * column_n)[interior], rtol=1e-9)
    assert np.all(levels[holder[held], np.flatnonzero(held)] == sinkage[held])
    shallower = np.mean(levels < sinkage, axis=0)
    assert np.all(ray_n[held] >= (shallower * column_n)[held] * (1 - 1e-12))
    assert np.all(ray_n[held] <= (share * column_n)[held] * (1 + 1e-12))


def test_radial_tyre_matches_native_contact_on_a_broad_bump():
    """Bump 3 is broad against the tyre (curvature radius 2.2 m): on its arc a radial tyre and MuJoCo's round
    collider should then agree. On the short bumps 1-2 the radial tyre envelopes the bump and the rigid sphere
    cannot (study S10 gives the difference). Before the leading edge the sphere, pressed 21 mm into the
    ground, also presses the bump's corner: two contacts, each a k_u spring, whose sum peaks there (10.95 kN
    at 6 cm before the edge, against the radial tyre's 10.30 kN on the arc)."""
    scenario = obstacle_scenario(HMMWV, "bump3", profile="point", run_up_m=1.0, run_out_m=1.0)
    native = simulate(scenario, "quarter-mujoco", "native", setup=VehicleSetup.as_in_report())
    radial = simulate(scenario, "quarter-mujoco", setup=RADIAL_CONSTANT_SPEED, backend="python")
    on_bump = native.front["x_m"] >= scenario.ground.leading_edge_m
    native_peak = native.front["normal_force_n"][on_bump].max()
    radial_peak = radial.front["normal_force_n"][radial.front["x_m"] >= scenario.ground.leading_edge_m].max()
    assert radial_peak == pytest.approx(native_peak, rel=0.05)
    assert native.front["normal_force_n"].max() == pytest.approx(radial_peak, rel=0.10)
    # Direction at the peak: the radial tyre's resultant against the native contact normal (towards the centre of
    # the bump's arc through the wheel centre, since the collider is a sphere).
    peak = int(np.argmax(radial.front["normal_force_n"]))
    lean_deg = math.degrees(
        math.asin(-radial.front["longitudinal_force_n"][peak] / radial.front["normal_force_n"][peak])
    )
    bump = scenario.ground
    x, z = radial.front["x_m"][peak], radial.front["wheel_z_m"][peak]
    # Positive lean: the reaction points back, as on the bump's rising face, where x < the arc's centre.
    native_lean_deg = math.degrees(math.atan2(bump.centre_m - x, z - (bump.height_m - bump.radius_m)))
    assert abs(native_lean_deg) > 1.0
    assert lean_deg == pytest.approx(native_lean_deg, abs=3.0)


def test_steady_drive_on_flat_snow_balances_compaction_and_rolling_resistance():
    """On flat plastic snow the radial tyre's front rays compact the snow they meet: the drive force must equal
    Bekker's closed form b P_w z_w (1 - u + u ln u) at the rut it leaves, plus rolling resistance."""
    snow = SnowCover(0.145, 0.25)
    scenario = obstacle_scenario(HMMWV, "flat", run_up_m=5.0, run_out_m=5.0, snow=snow, profile="point")
    result = simulate(scenario, "quarter-mujoco", setup=VehicleSetup())
    wheel = result.front
    steady = (wheel["x_m"] > 4.0) & (wheel["x_m"] < 9.0)
    rolling_radius = HMMWV.tire_radius_m - static_deflection_m(radial_tire(HMMWV), HMMWV.static_load_n)
    drive_n = float(np.mean(wheel["drive_torque_nm"][steady])) / rolling_radius
    rut_m = float(np.median(wheel["sinkage_m"][steady]))
    law = scenario.snow_law
    closed_form = float(law.compaction_resistance_n(rut_m, HMMWV.tire_width_m))
    rolling = ROLLING_RESISTANCE_COEFFICIENT * float(np.mean(wheel["normal_force_n"][steady]))
    assert drive_n == pytest.approx(closed_form + rolling, rel=0.02)
    assert result.crossed
    assert np.ptp(result.body["speed_mps"][steady]) < 0.01 * scenario.speed_mps


ENERGY_BALANCE_CASES = [
    pytest.param("linear", 180, 0.005, id="linear"),
    pytest.param("square-root", 90, 0.03, id="square-root-90-rays", marks=pytest.mark.slow),
    pytest.param("square-root", 180, 0.025, id="square-root", marks=pytest.mark.slow),
    pytest.param("square-root", 360, 0.01, id="square-root-360-rays", marks=pytest.mark.slow),
]
"""(ray law, rays, tolerance). The square-root law's semi-elliptic footprint rises steeply at its edges, where the
rut between two rays' columns is interpolated, and its balance closes to the rays' spacing (measured: 2.4, 1.8,
0.75, 0.18 % at 90, 180, 360, 720 rays; the linear law's 0.04 %). The Python loop root-finds every ray at every
step: the square-root cases are slow (90 rays: 40-80 s), the linear law's is the quick suite's."""


@pytest.mark.parametrize(("law", "rays", "tolerance"), ENERGY_BALANCE_CASES)
def test_energy_balance_of_a_driven_crossing_in_snow(law, rays, tolerance):
    """Drive work = kinetic + potential change + damper, rolling and snow-compaction losses + the change of the
    energy stored in the tyre's rays, over bump 1 under plastic snow, within ``tolerance``. The compaction loss is
    taken from the rut the run leaves (b times the closed-form work per area of each node's new sinkage), not from
    the forces the run applied; the mechanical energy is MuJoCo's own (kinetic, gravity and joint springs)."""
    import mujoco

    from snowcontact import resolve_run
    from snowcontact.drive import SpeedController
    from snowcontact.multibody.contact import passive_callback
    from snowcontact.multibody.prepare import prepare_run
    from snowcontact.snow import compaction_work_j_per_m2
    from snowcontact.tire import rolling_resistance_n

    scenario = obstacle_scenario(HMMWV, "bump1", snow=SnowCover(0.145, 0.25), run_up_m=1.0, run_out_m=1.0)
    run = prepare_run(resolve_run(scenario, "quarter-mujoco", setup=VehicleSetup(ray_count=rays, ray_law=law)))
    model, data, contact = run.mj_model, run.data, run.contact
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    wheel, travel = contact.wheel_body_ids[0], model.joint("travel").dofadr[0]
    velocity = np.zeros(6)
    powers, energies, springs = [], [], []
    previous = controller = None
    with passive_callback(contact.callback):
        for step in range(run.steps + 1):
            mujoco.mj_forward(model, data)
            x, z = contact.wheel_positions(data)
            forces = contact.evaluate(x, z)
            if previous is None:  # the snow under the tyre at rest was compacted before the run began
                contact.ruts.commit(x, x, forces, forces)
                rut_before = contact.ruts.rut.sinkage_nodes_m.copy()
            else:
                contact.ruts.commit(previous[0], x, previous[1], forces)
            previous = (x, forces)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, wheel, velocity, 0)
            rolling_n = float(rolling_resistance_n(forces.normal_force_n)[0])
            powers.append(
                (forces.traction_n[0] * velocity[3], np.sum(model.dof_damping * data.qvel**2), rolling_n * velocity[3])
            )
            energies.append(float(np.sum(data.energy)))
            springs.append(float(np.sum(ray_spring_energy_j(contact.tire, forces.ray_force_n))))
            if step == run.steps:
                break
            if controller is None:
                controller = SpeedController.for_vehicle(
                    scenario.speed_mps,
                    float(model.body_subtreemass[model.body("carriage").id]),
                    1,
                    VehicleSetup().wheel_torque_limit_nm / contact.rolling_radius_m,
                    -float(np.sum(forces.fx_n)),
                )
            contact.traction_command_n[:] = controller.command_n(float(data.qvel[travel]), model.opt.timestep)
            mujoco.mj_step(model, data)
    drive_j, damper_j, rolling_j = (np.trapezoid(column, dx=model.opt.timestep) for column in np.array(powers).T)
    law = scenario.snow_law
    pressed = compaction_work_j_per_m2(contact.ruts.rut.sinkage_nodes_m, law.max_sinkage_m, law.strength_pa)
    already = compaction_work_j_per_m2(rut_before, law.max_sinkage_m, law.strength_pa)
    compaction_j = HMMWV.tire_width_m * contact.ruts.rut.spacing_m * float(np.sum(pressed - already))
    terms = {
        "mechanical": energies[-1] - energies[0],
        "damper": damper_j,
        "rolling": rolling_j,
        "compaction": compaction_j,
        "tyre springs": springs[-1] - springs[0],
    }
    assert drive_j > 0.0 and compaction_j > 0.0
    assert sum(terms.values()) == pytest.approx(drive_j, rel=tolerance), (drive_j, terms)


def test_low_torque_in_deep_snow_sticks_at_bump1_and_double_the_torque_crosses():
    """30 cm of snow over bump 1 at a 3 km/h crawl: 350 N m per wheel (800 N of tractive force) holds the speed on
    the flat snow (about 700 N of resistance) but cannot lift the wheel onto the bump: the vehicle stops at its
    leading face. Twice the torque crosses."""
    scenario = obstacle_scenario(
        HMMWV, "bump1", 3.0, run_up_m=2.0, run_out_m=2.0, snow=SnowCover(0.3, 0.25), profile="point"
    )
    weak = simulate(scenario, "quarter-mujoco", setup=VehicleSetup(wheel_torque_limit_nm=350.0))
    strong = simulate(scenario, "quarter-mujoco", setup=VehicleSetup(wheel_torque_limit_nm=700.0))
    bump = scenario.ground
    assert not weak.crossed
    assert bump.leading_edge_m - HMMWV.tire_radius_m < weak.stopped_at_m < bump.trailing_edge_m
    on_flat = weak.front["x_m"] < bump.leading_edge_m - HMMWV.tire_radius_m
    assert weak.body["speed_mps"][on_flat].min() > 0.95 * scenario.speed_mps  # the flat snow alone is no obstacle
    assert strong.crossed
    assert strong.front["x_m"][-1] >= scenario.distance_m


@pytest.mark.parametrize("tire_model", ["radial", "point"])
def test_a_crawl_stopped_at_a_bumps_face_with_drive_in_hand_is_not_stuck(tire_model):
    """At 2 km/h on bare ground the quarter car meets bump 1's face with too little momentum to climb it: it stops
    there, and rolls back a little, with its drive torque far below the driveline's 2,203 N m and its tyre far from
    its grip. That vehicle is not stuck: the driver's integral raises the command and it climbs the bump (a run
    ended at the first stop called it stuck, by traction)."""
    scenario = obstacle_scenario(HMMWV, "bump1", 2.0, run_up_m=0.5, run_out_m=0.5)
    run = simulate(scenario, "quarter-mujoco", setup=VehicleSetup(tire_model, "normal", "torque"))
    speed = run.body["speed_mps"]
    stop = int(np.argmax(speed <= 0.0))
    assert speed[stop] <= 0.0 and run.front["x_m"][stop] < scenario.ground.leading_edge_m  # stopped at its face
    assert run.front["drive_torque_nm"][stop] < 0.7 * VehicleSetup().wheel_torque_limit_nm
    assert run.crossed and run.stopped_at_m is None
    assert run.front["x_m"][-1] >= scenario.distance_m and speed[-1] > 0.0


@pytest.mark.slow
def test_a_crawl_stopped_short_of_its_drives_limit_goes_on_in_both_step_loops():
    """The stop rule of both step loops (``stepping.drive_at_limit``) on the crawl above: the same rows."""
    scenario = obstacle_scenario(HMMWV, "bump1", 2.0, run_up_m=0.5, run_out_m=0.5)
    setup = VehicleSetup("point", "normal", "torque")
    python, compiled = (simulate(scenario, "quarter-mujoco", backend=b, setup=setup) for b in ("python", "compiled"))
    np.testing.assert_array_equal(compiled.time_s, python.time_s)
    np.testing.assert_allclose(compiled.body["speed_mps"], python.body["speed_mps"], rtol=0, atol=1e-12)


def test_belly_in_deep_snow_adds_its_compaction_drag():
    """In 1.2 m of snow the tyres sink 60 cm, more than the 40.6 cm clearance: the belly compacts the snow between
    the tracks. Its drag is its quarter of the belly width times the Wong work per area at the belly's measured
    penetration, row by row, and the steady drive force is the tyre's closed-form compaction and rolling
    resistance, the bulldozing of the snow above its centre (buried past it) plus that drag while the tyre's
    traction lasts. Here it does not: the belly rests on the snow too
    and the unloaded tyre's drive is held at its Mohr-Coulomb limit c A + N tan phi, below the resistance, and
    the vehicle slows (``test_belly``: it gets stuck)."""
    from snowcontact.params import BELLY_WIDTH_M
    from snowcontact.ride import belly_clearance_m
    from snowcontact.snow import bulldozing_resistance_n, compaction_work_j_per_m2

    scenario = obstacle_scenario(HMMWV, "flat", run_up_m=3.0, run_out_m=3.0, snow=SnowCover(1.2, 0.25))
    # The point tyre: the radial one's rays cover its lower half, less than this 60 cm sinkage (validity warns).
    result = simulate(scenario, "quarter-mujoco", setup=VehicleSetup("point", "normal", "torque"))
    wheel = result.front
    steady = wheel["x_m"] > 2.0
    law = scenario.snow_law
    penetration_m = np.maximum(-belly_clearance_m(result)[steady], 0.0)
    assert float(np.median(penetration_m)) > 0.01 and np.all(penetration_m < law.max_sinkage_m)  # no belly bulldozing
    pressed_m = np.minimum(penetration_m, law.max_sinkage_m)
    belly_n = BELLY_WIDTH_M / 4 * compaction_work_j_per_m2(pressed_m, law.max_sinkage_m, law.strength_pa)
    np.testing.assert_allclose(result.body["belly_drag_n"][steady], belly_n, rtol=1e-3, atol=0.5)
    drive_n = wheel["drive_torque_nm"][steady] / (HMMWV.tire_radius_m - HMMWV.static_tire_deflection_m)
    tyre_n = law.compaction_resistance_n(wheel["sinkage_m"][steady], HMMWV.tire_width_m)
    buried_m = 1.2 - wheel["wheel_z_m"][steady]
    assert np.all(buried_m > 0.05)
    pushed_n = bulldozing_resistance_n(HMMWV.tire_width_m, law.strength_pa, buried_m)
    resistance_n = tyre_n + ROLLING_RESISTANCE_COEFFICIENT * wheel["normal_force_n"][steady] + pushed_n + belly_n
    np.testing.assert_allclose(wheel["motion_resistance_n"][steady], resistance_n, rtol=1e-6)
    limit_n = HMMWV.contact_area_m2 * SNOW_COHESION_PA + wheel["normal_force_n"][steady] * math.tan(
        math.radians(SNOW_FRICTION_ANGLE_DEG)
    )
    np.testing.assert_allclose(drive_n, limit_n, rtol=1e-9)
    assert np.all(drive_n < resistance_n)
    assert np.all(np.diff(result.body["speed_mps"][steady]) < 0.0)


@pytest.mark.parametrize("model", ["quarter-mujoco", "half-mujoco"])
def test_the_belly_clears_flat_bare_ground_by_the_ground_clearance_with_the_radial_tyre(model):
    """The radial tyre deflects 3.2 cm at rest, not the point tyre's 2.1 cm: the belly keeps 0.406 m all the same."""
    from snowcontact.ride import belly_clearance_m

    scenario = obstacle_scenario(HMMWV, "flat", run_up_m=1.0, run_out_m=1.0)
    result = simulate(scenario, model, setup=VehicleSetup())
    assert belly_clearance_m(result)[0] == pytest.approx(HMMWV.ground_clearance_m, abs=1e-3)


def test_a_footprint_pressed_in_any_order_leaves_the_same_rut():
    from snowcontact.snow import RutMemory

    x = np.linspace(1.0, 1.4, 41)
    sinkage = 0.05 * np.sin(np.linspace(0.0, np.pi, 41))
    forward, backward = RutMemory(0.0, 2.0), RutMemory(0.0, 2.0)
    forward.press(x, sinkage)
    backward.press(x[::-1].copy(), sinkage[::-1].copy())
    assert forward.sinkage_nodes_m.max() > 0.04
    assert np.array_equal(forward.sinkage_nodes_m, backward.sinkage_nodes_m)
