"""Native MuJoCo contact is the report's tyre spring: in statics and in motion.

MuJoCo's soft contact pushes with f = (a_ref - a_c) / R: its solref spring and an added mass 1 / R on the
wheel (``mjcf.NATIVE_TIRE_IMPEDANCE``). The statics (a_c = 0) see only the spring, so a tyre calibrated on its
static deflection can still hop far too slowly: it did, at 6.5 Hz instead of 12.8 Hz, when the ground's default
solimp and condim mixed into the contact and made the added mass 180 kg on a 65 kg wheel. These tests measure
the free wheel hop and the wheel's inertia against the parameters.
"""

import math

import mujoco
import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.multibody import mjcf
from snowcontact.multibody.scenes import build_model

HMMWV = vehicle("hmmwv")
SETTLE_S = 3.0
"""From qpos0 to rest: the body mode (1.6 Hz, 22 % of critical) decays by e^-6.6 in this time."""
KICK_MPS = 0.05
"""Upward velocity given to the wheel at rest: about 0.6 mm of wheel hop against 21 mm of tyre deflection."""
RECORD_S = 0.6
SAMPLE_EVERY = 4
"""Steps between samples for the mode fit (2 ms, 45 samples a wheel-hop period)."""


def _native_model(model: str = "quarter-mujoco") -> mujoco.MjModel:
    bare = obstacle_scenario(HMMWV, "flat", run_up_m=1.0, run_out_m=1.0, snow=SnowCover(0.0), profile="point")
    return build_model(bare, model, "native", VehicleSetup.as_in_report())


def _at_rest(mj_model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(mj_model)
    for _ in range(round(SETTLE_S / mj_model.opt.timestep)):
        mujoco.mj_step(mj_model, data)
    return data


def _dominant_mode(samples: np.ndarray, dt_s: float, order: int) -> complex:
    """Continuous-time pole s (Im s > 0) of the largest oscillation in a free linear response, by Prony's
    method: fit samples[k] as a linear combination of the ``order`` samples before it, take the roots of
    that recurrence, then the samples' amplitude on each root."""
    history = np.column_stack([samples[order - i : len(samples) - i] for i in range(1, order + 1)])
    coefficients, *_ = np.linalg.lstsq(history, samples[order:], rcond=None)
    roots = np.roots(np.r_[1.0, -coefficients]).astype(complex)
    amplitudes, *_ = np.linalg.lstsq(roots[None, :] ** np.arange(len(samples))[:, None], samples, rcond=None)
    oscillating = np.flatnonzero(roots.imag > 0)
    return complex(np.log(roots[oscillating[np.argmax(np.abs(amplitudes[oscillating]))]]) / dt_s)


def _quarter_car_modes() -> np.ndarray:
    """Poles of the analytic two-mass quarter-car (body and wheel on k_s, c_s; wheel on k_u)."""
    c = HMMWV
    k_s, c_s, k_u = c.spring_stiffness_n_per_m, c.damping_n_s_per_m, c.tire_stiffness_n_per_m
    mass = np.diag([c.sprung_mass_kg, c.unsprung_mass_kg])
    stiffness = np.array([[k_s, -k_s], [-k_s, k_s + k_u]])
    damping = np.array([[c_s, -c_s], [-c_s, c_s]])
    state = np.block(
        [[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(mass, stiffness), -np.linalg.solve(mass, damping)]]
    )
    return np.linalg.eigvals(state)


@pytest.fixture(scope="module")
def quarter():
    mj_model = _native_model()
    return mj_model, _at_rest(mj_model)


def test_native_quarter_car_hops_at_the_wheel_hop_frequency(quarter):
    mj_model, rest = quarter
    data = mujoco.MjData(mj_model)
    mujoco.mj_copyData(data, mj_model, rest)
    data.qvel[mj_model.joint("suspension").dofadr[0]] += KICK_MPS
    heights = []
    for step in range(round(RECORD_S / mj_model.opt.timestep)):
        mujoco.mj_step(mj_model, data)
        if step % SAMPLE_EVERY == 0:
            heights.append(data.body("wheel").xpos[2])
    # The wheel's rise per sample has no constant part: a sum of the body and wheel-hop modes.
    hop = _dominant_mode(np.diff(heights), SAMPLE_EVERY * mj_model.opt.timestep, order=4)
    hop_hz = abs(hop) / (2 * math.pi)  # undamped natural frequency of the mode
    c = HMMWV
    k_s, k_u, m_u = c.spring_stiffness_n_per_m, c.tire_stiffness_n_per_m, c.unsprung_mass_kg
    expected_hz = math.sqrt((k_s + k_u) / m_u) / (2 * math.pi)
    assert hop_hz == pytest.approx(expected_hz, rel=0.05)
    # Closer: the suspension damper couples body and wheel (|s| 2.2 % below the formula); the analytic
    # two-mass model has the same mode, and native contact only adds its 0.2 kg (0.15 % in frequency).
    analytic = max(_quarter_car_modes(), key=abs)
    assert abs(hop) == pytest.approx(abs(analytic), rel=0.005)
    assert -hop.real / abs(hop) == pytest.approx(-analytic.real / abs(analytic), rel=0.01)


def test_native_quarter_car_static_tyre_deflection_is_the_load_over_k_u(quarter):
    mj_model, rest = quarter
    deflection_m = HMMWV.tire_radius_m - rest.body("wheel").xpos[2]
    assert deflection_m == pytest.approx(HMMWV.static_load_n / HMMWV.tire_stiffness_n_per_m, rel=0.02)
    # At rest the contact is its spring alone (f = a_ref / R), so the deflection was right before the wheel-hop
    # fix too; the force was 0.07 % short of the load then, the solver stopping early (NATIVE_SOLVER_TOLERANCE).
    mujoco.mj_forward(mj_model, rest)
    wrench = np.zeros(6)
    mujoco.mj_contactForce(mj_model, rest, 0, wrench)
    assert wrench[0] == pytest.approx(HMMWV.static_load_n, rel=1e-6)


@pytest.mark.parametrize("model", ["quarter-mujoco", "half-mujoco", "full-mujoco"])
def test_native_contact_adds_no_mass_to_the_wheels(model):
    """A vertical force on a wheel standing on the ground accelerates it as its own mass would: the contact
    resists it only through its spring (a displacement), not at once. On a slide joint the wheel's inverse mass
    along the vertical is 1 / m_u whatever carries it."""
    mj_model = _native_model(model)
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)  # qpos0: every tyre at its static deflection
    wheels = [mj_model.body(f"{p}wheel") for p in mjcf.wheel_prefixes(mj_model)]
    at_rest = data.qacc.copy()
    jacobian = np.zeros((3, mj_model.nv))
    for wheel in wheels:
        mujoco.mj_jacBodyCom(mj_model, data, jacobian, None, wheel.id)
        data.xfrc_applied[wheel.id, 2] = force_n = 100.0
        mujoco.mj_forward(mj_model, data)
        data.xfrc_applied[wheel.id, 2] = 0.0
        acceleration = jacobian[2] @ (data.qacc - at_rest)
        assert acceleration * HMMWV.unsprung_mass_kg / force_n == pytest.approx(1.0, rel=0.01), wheel.name
    assert data.ncon == len(wheels) and set(data.contact.dim) == {1}, "one frictionless contact per tyre"
    assert len({w.invweight0[0] for w in wheels}) == 1, "native_solref's A_hat is every wheel's"
