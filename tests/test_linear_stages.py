"""The radial tyre's RK4 stages linearised about the step's start (``WongContact.stage_forces``).

Evaluating 180 rays at each of RK4's four stages is what made the default tyre slow; a step now evaluates them
at most once, at the state it starts from, with the Jacobian of their resultant, and the later stages move that
resultant by the Jacobian; where the last base predicted the forces at the end of its span well, the next one
serves two steps (``step_end_forces``). Checked here: the Jacobian is the rays' own derivative (central
differences), a base serves one step, or two after a prediction that fitted, and whole runs over bumps 1-3 keep
their peak forces within 0.1 % of the tyre evaluated in full at every stage. That the plugin linearises exactly
as the Python reference does is the whole-run agreement of ``test_native_setups``.
"""

from __future__ import annotations

import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.multibody import contact as contact_module
from snowcontact.multibody.contact import LINEAR_SPAN_STEPS, LINEAR_STAGES
from snowcontact.multibody.prepare import prepare_run
from snowcontact.multibody.stepping import _step_blocks
from snowcontact.runs import resolve_run

HMMWV = vehicle("hmmwv")
STEP_M = 1e-6
"""Half-width of the central differences, m: far below the 0.5 mm samples, above round-off."""


def _contact(depth_m: float = 0.145, snow_surface: str = "uniform"):
    snow = SnowCover(depth_m, 0.25, memory="plastic")
    scenario = obstacle_scenario(HMMWV, "bump1", snow=snow, snow_surface=snow_surface, run_up_m=1.0)
    run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", VehicleSetup()))
    return run, run.contacts[0]


def _checked_jacobians(contact, wheel_x_m, wheel_z_m, rear_offset_m: float, step_m: float = STEP_M) -> int:
    """At each (x, z) of the front wheel (the rear wheel ``rear_offset_m`` along and 1 cm lower) where a wheel
    carries a ton, the rays' Jacobian against central differences of ``evaluate``, to 1e-6 of its largest
    entry; how many states were checked."""
    checked = 0
    for x_m in wheel_x_m:
        for z_m in wheel_z_m:
            x, z = np.array([x_m, x_m + rear_offset_m]), np.array([z_m, z_m - 0.01])
            forces = contact.evaluate(x, z)
            if np.max(forces.fz_n) < 1e3:
                continue
            numeric = np.empty((2, 2, 2))
            for motion, (dx, dz) in enumerate(((step_m, 0.0), (0.0, step_m))):
                ahead = contact.evaluate(x + dx, z + dz)
                behind = contact.evaluate(x - dx, z - dz)
                numeric[:, 0, motion] = (ahead.ray_fx_n - behind.ray_fx_n) / (2 * step_m)
                numeric[:, 1, motion] = (ahead.fz_n - behind.fz_n) / (2 * step_m)
            scale = np.max(np.abs(numeric))
            assert scale > 1e4  # a stiffness, N/m
            np.testing.assert_allclose(forces.ray_jacobian, numeric, rtol=0, atol=1e-6 * scale)
            checked += 1
    return checked


@pytest.mark.parametrize("snow_surface", ["uniform", "level"])
def test_jacobian_is_the_rays_own_derivative(snow_surface):
    """On the snow, the bump's faces and an old rut the rear rays stand on, d(ray_fx, fz)/d(x, z) is what
    central differences of ``evaluate`` give, to 1e-6 of its largest entry; also under level snow, thinner over
    the bump, whose z_w varies along the track (a ray's column moves with it)."""
    _, contact = _contact(0.3 if snow_surface == "level" else 0.145, snow_surface)
    # Level snow's z_w is linear between the 0.5 mm samples, with a kink at each: a difference straddling one
    # is no derivative. At 1e-8 m a ray's column does once in 25,000, still far above round-off.
    step_m = STEP_M if snow_surface == "uniform" else 1e-8
    rut = contact.ruts.rut
    rut.sinkage_nodes_m[:] = 0.03 * np.sin(0.01 * np.arange(rut.sinkage_nodes_m.size)) ** 2
    # Flat snow, the bump's rise, top and fall (bump1 starts at 1 m).
    assert _checked_jacobians(contact, (0.3, 0.9, 1.05, 1.2, 1.4), (0.40, 0.46, 0.55), 0.05, step_m) >= 8


def test_jacobian_over_a_snow_fields_strips_is_the_rays_own_derivative():
    """Over a snow field whose strips under the tyre lie at their own levels, varying along the track, the
    square-root rays' columns press each strip from its own level: d(ray_fx, fz)/d(x, z) is still what central
    differences of ``evaluate`` give, to 1e-6 of its largest entry."""
    from snowcontact import SnowField

    snow = SnowCover(0.145, 0.25, memory="plastic")
    scenario = obstacle_scenario(HMMWV, "flat", 6.0, snow=snow, run_up_m=0.5, run_out_m=0.5)
    field = SnowField(scenario, -6.0, 8.0, half_width_m=1.2)
    nodes = np.arange(field.x_m.size)
    for row, strip in enumerate(field.strips):  # strips rutted to between 0 and 6 cm, each along its own wave
        strip.sinkage_nodes_m[:] = 0.06 * np.sin(0.003 * nodes + 0.7 * row) ** 2 * (row % 3 != 0)
    run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", VehicleSetup(), field=field))
    contact = run.contacts[0]
    assert len(contact.ruts.field_strips) > 10
    assert _checked_jacobians(contact, (0.3, 0.9, 1.6, 2.2), (0.42, 0.46, 0.5), -3.3) >= 6


def test_a_base_serves_one_step_and_the_reach():
    """``stage_forces`` linearises about the base for one RK4 step's stages near it; after them, or farther
    than the reach, the rays are evaluated in full (``evaluate``'s values)."""
    _, contact = _contact()
    x, z = np.array([1.02, -2.28]), np.array([0.47, 0.47])
    contact.rebase(x, z, contact.evaluate(x, z))
    near_x = x + 1e-3
    full = contact.evaluate(near_x, z)
    linear = [contact.stage_forces(near_x, z).fz_n for _ in range(LINEAR_STAGES)]
    assert all(np.array_equal(linear[0], values) for values in linear)
    assert not np.array_equal(linear[0], full.fz_n)
    np.testing.assert_allclose(linear[0], full.fz_n, rtol=1e-3)  # 1 mm on the bump's rise: second order
    np.testing.assert_array_equal(contact.stage_forces(near_x, z).fz_n, full.fz_n)  # the step is over
    contact.rebase(x, z, contact.evaluate(x, z))
    far_x = x + 0.06
    np.testing.assert_array_equal(contact.stage_forces(far_x, z).fz_n, contact.evaluate(far_x, z).fz_n)


def _served_one_step(contact, x, z):
    """Rebase at (x, z) and use the base for one step's stages near it."""
    contact.rebase(x, z, contact.evaluate(x, z))
    for _ in range(LINEAR_STAGES):
        contact.stage_forces(x + 1e-3, z)


def test_a_base_that_predicted_well_serves_two_steps():
    """At a step's end the forces are evaluated in full unless the base has served one step and the last base's
    prediction fitted: then they are linearised about it, nothing is evaluated, and its stages serve a second
    step; after that, or where the prediction was off, or farther than the reach, a full evaluation."""
    _, contact = _contact()
    x, z = np.array([1.02, -2.28]), np.array([0.47, 0.47])
    ahead = x + 2e-3
    contact.span_fits = True
    _served_one_step(contact, x, z)
    forces, in_full = contact.step_end_forces(ahead, z)
    assert not in_full and contact.stage_base_span == LINEAR_SPAN_STEPS
    base = contact.stage_base[2]
    np.testing.assert_allclose(forces.fz_n, contact.evaluate(ahead, z).fz_n, rtol=1e-3)
    expected = base.fz_n + base.ray_jacobian[:, 1, 0] * 2e-3
    np.testing.assert_allclose(forces.fz_n, expected, rtol=1e-15)
    linear = [contact.stage_forces(ahead + 1e-3, z).fz_n for _ in range(LINEAR_STAGES)]  # the second step's
    assert all(np.array_equal(linear[0], values) for values in linear)
    assert contact.stage_base[2] is base
    forces, in_full = contact.step_end_forces(ahead + 2e-3, z)  # the span is over
    assert in_full and np.array_equal(forces.fz_n, contact.evaluate(ahead + 2e-3, z).fz_n)
    assert contact.stage_base_span == 1 and contact.stage_base[2] is not base
    for fits, reach_m in ((False, 2e-3), (True, 0.06)):
        contact.span_fits = fits
        _served_one_step(contact, x, z)
        assert contact.step_end_forces(x + reach_m, z)[1]


def test_a_span_fits_where_its_prediction_was_within_the_tolerance(monkeypatch):
    """The check at a full evaluation: the base's linearised fz against the full one, to a quarter of the
    tolerance after one step (the error grows as the span's square); the floor keeps a wheel in the air from
    judging by its own vanishing force."""
    _, contact = _contact()
    x, z = np.array([1.02, -2.28]), np.array([0.47, 0.47])
    _served_one_step(contact, x, z)
    base = contact.stage_base[2]
    moved = x + 2e-3
    full = contact.evaluate(moved, z)
    predicted = base.fz_n + (base.ray_jacobian[:, 1, 0] * 2e-3 + base.ray_jacobian[:, 1, 1] * 0.0)
    error = np.max(np.abs(full.fz_n - predicted) / (np.abs(full.fz_n) + contact_module.LINEAR_SPAN_FORCE_FLOOR_N))
    assert error > 0.0
    for tolerance, fits in ((4.01 * error, True), (3.99 * error, False)):
        monkeypatch.setattr(contact_module, "LINEAR_SPAN_TOLERANCE", tolerance)
        assert contact._span_fits(moved, z, full) is fits
    contact.rebase(x, z, contact.evaluate(x, z))  # a base that served no stage yet checks nothing
    assert not contact._span_fits(moved, z, full)


def test_without_the_check_every_step_ends_in_full(monkeypatch):
    """A zero tolerance takes no base past one step: every step's end is then evaluated in full (the stages
    alone linearised), as before spans; with the tolerance, on level snow every other step's end is not."""
    x0, z = np.array([0.0, -3.3]), np.array([0.47, 0.47])  # on the level before bump 1
    for tolerance, most_in_full in ((contact_module.LINEAR_SPAN_TOLERANCE, 0.6), (0.0, 1.0)):
        monkeypatch.setattr(contact_module, "LINEAR_SPAN_TOLERANCE", tolerance)
        _, contact = _contact()
        in_full = []
        for step in range(40):
            x = x0 + 2e-3 * step
            in_full.append(contact.step_end_forces(x, z)[1])
            for _ in range(LINEAR_STAGES):
                contact.stage_forces(x + 1e-3, z)
        assert in_full[0] and np.mean(in_full) <= most_in_full
        if tolerance == 0.0:
            assert all(in_full)


@pytest.mark.parametrize("obstacle", ["bump1", "bump2", "bump3"])
def test_peak_forces_within_a_thousandth_of_the_tyre_evaluated_at_every_stage(obstacle):
    """The half-car with the defaults over each bump under 14.5 cm of snow: the linearised stages keep every
    wheel's peak normal force within 0.1 % (the issue's bound) of the tyre evaluated in full at each stage,
    and the whole normal-force history within 1 % of its range."""
    scenario = obstacle_scenario(HMMWV, obstacle, snow=SnowCover(0.145, 0.25, memory="plastic"), run_up_m=1.0)
    normal = {}
    for linear in (True, False):
        run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", VehicleSetup()))
        for contact in run.contacts:
            contact.linear_stages = linear
        blocks = [rows for rows, _ in _step_blocks(run, "wong", "compiled")]
        normal[linear] = np.concatenate([rows["outputs"]["normal_force_n"] for rows in blocks])
    assert normal[True].shape == normal[False].shape
    peak_linear, peak_full = normal[True].max(axis=0), normal[False].max(axis=0)
    assert np.all(peak_full > 1.2 * np.median(normal[False], axis=0))  # the bump was met
    np.testing.assert_allclose(peak_linear, peak_full, rtol=1e-3)
    assert np.max(np.abs(normal[True] - normal[False])) < 0.01 * np.ptp(normal[False])
