"""Calibration on compiled MuJoCo: what the generated models can only get from their compiled form.

``native_solref``: the tyre collider's solref that makes native contact the report's tyre spring;
``home_keyframe_qpos``: the static equilibrium written as the ``home`` keyframe;
``static_deflections_m``: the tyres' static deflections under native contact (a check of both).
Each compiles a document of ``mjcf`` on flat bare ground.
"""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from snowcontact.multibody.mjcf import CAB_JOINTS, NATIVE_TIRE_IMPEDANCE, compile_scene, scene_xml, wheel_prefixes
from snowcontact.vehicles import VehicleCorner

NATIVE_TIRE_DAMPING_RATIO = 0.0
"""Tyre damping of native contact, of the critical sqrt(k_u m_u): none, as the report's tyre spring."""
HOME_QACC_TOLERANCE = 1e-8
"""Largest |qacc| (m/s^2, rad/s^2) left at the ``home`` keyframe by ``home_keyframe_qpos``."""


def native_solref(make_xml, corner: VehicleCorner) -> str:
    """Solref (-stiffness, -damping) that makes the tyres' native contact the report's tyre spring k_u.

    With the direct solref and a constant impedance d = d_w, MuJoCo's reference acceleration at penetration r
    (negative) and normal velocity v is a_ref = -(stiffness / d) r - (damping / d) v, and the contact force
    f = (a_ref - a_c) / R with R = (1 - d) / d A_hat is

        f = -stiffness / ((1 - d) A_hat) r - damping / ((1 - d) A_hat) v - a_c / R:

    a spring, a damper and the small added mass of ``NATIVE_TIRE_IMPEDANCE``. So stiffness = k_u (1 - d) A_hat,
    whatever the wheel's true inverse mass and the vehicle's attitude. A_hat (the contact's ``efc_R`` times
    d / (1 - d)) is the wheel body's ``invweight0``: the mean of its translational inverse mass over x, y and z
    at qpos0, 1 / (3 m_u) for the quarter-car's wheel, which moves only vertically. Every wheel of a model has
    the front one's A_hat (``tests/test_native_hop.py``).
    """
    model = compile_scene(make_xml("-1 0"), scene_xml("vehicle.xml"))  # A_hat does not depend on the solref
    a_hat = model.body(f"{wheel_prefixes(model)[0]}wheel").invweight0[0]
    scale = (1.0 - NATIVE_TIRE_IMPEDANCE) * a_hat
    k_u = corner.tire_stiffness_n_per_m
    damping_n_s_per_m = 2 * NATIVE_TIRE_DAMPING_RATIO * math.sqrt(k_u * corner.unsprung_mass_kg)
    return f"{-k_u * scale:.8g} {-damping_n_s_per_m * scale + 0.0:.8g}"  # + 0.0 writes 0, not -0


def static_deflections_m(vehicle: str) -> list[float]:
    """Static tyre penetration of each wheel on flat ground under native contact, m."""
    import mujoco

    model = compile_scene(vehicle, scene_xml("vehicle.xml"))
    data = mujoco.MjData(model)
    wheels = wheel_prefixes(model)
    for _ in range(int(3.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    radius = model.geom(f"{wheels[0]}tire_collider").size[0]
    return [radius - data.body(f"{p}wheel").xpos[2] for p in wheels]


def home_keyframe_qpos(vehicle: str, max_iterations: int = 20, step_m: float = 1e-7) -> list[float]:
    """The vehicle's static equilibrium at rest on flat bare ground under native contact: all nq entries.

    Newton's method on qacc = 0 over the heave, pitch, roll, suspension and cab dofs
    (those the model has) of the compiled scene, from qpos0, with a finite-difference Jacobian. Solved rather
    than taken from the tyre spring because the half-car's rear tyre deflects less than the front one that
    sets the body height (``native_solref`` gives each tyre the report's stiffness, to the 8 digits it is
    written with). Travel and spin keep qpos0: at rest no force acts along them.

    Each solved entry is rounded to the decimal grid of its resolution (``_home_grid``): the digits below
    it are round-off of the linear solve, which differs between machines, and would make the generated
    files differ too.

    Raises:
        RuntimeError: no equilibrium to ``HOME_QACC_TOLERANCE`` within ``max_iterations``.
    """
    import mujoco

    model = compile_scene(vehicle, scene_xml("vehicle.xml"))
    # A fresh warmstart of qacc = 0 can pass the solver's convergence test as it is, which would hide
    # the very residual being driven to zero.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    data = mujoco.MjData(model)
    names = ["heave", "pitch", "roll", *(f"{p}suspension" for p in wheel_prefixes(model)), *CAB_JOINTS]
    joints = [model.joint(n) for n in names if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0]
    qpos_adr = np.array([j.qposadr[0] for j in joints])
    dof_adr = np.array([j.dofadr[0] for j in joints])

    def residual(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        return data.qacc[dof_adr].copy()

    def jacobian(q: np.ndarray, qacc: np.ndarray) -> np.ndarray:
        columns = np.empty((len(joints), len(joints)))
        for column, adr in enumerate(qpos_adr):
            shifted = q.copy()
            shifted[adr] += step_m
            columns[:, column] = (residual(shifted) - qacc) / step_m
        return columns

    qpos = model.qpos0.copy()
    for _ in range(max_iterations):
        qacc = residual(qpos)
        slopes = jacobian(qpos, qacc)
        qpos[qpos_adr] -= np.linalg.solve(slopes, qacc)
        # Once within the tolerance, the step just taken carries the solve to round-off (Newton converges
        # quadratically), so where it stopped does not depend on the machine.
        if np.max(np.abs(qacc)) < HOME_QACC_TOLERANCE / 2:
            exponents = _home_grid_exponents(slopes)
            qpos[qpos_adr] = [
                float(Decimal(round(q / 10.0**e)).scaleb(e)) for q, e in zip(qpos[qpos_adr], exponents, strict=True)
            ]
            left = np.max(np.abs(residual(qpos)))
            if left >= HOME_QACC_TOLERANCE:  # the grid's bound holds where the solve is linear; say so if not
                raise RuntimeError(f"the rounded home keyframe leaves |qacc| {left:.3g} >= {HOME_QACC_TOLERANCE:g}")
            return qpos.tolist()
    raise RuntimeError(f"no static equilibrium within {max_iterations} Newton iterations (|qacc| {np.abs(qacc).max()})")


def _home_grid_exponents(jacobian: np.ndarray) -> list[int]:
    """The decimal step each solved ``home`` entry is rounded to, as its power of ten e (step 10^e).

    Entry i moved by dq_i changes qacc_j by J_ji dq_i, so rounding every entry to within
    HOME_QACC_TOLERANCE / (4 n max_j |J_ji|) moves each qacc by at most a quarter of the tolerance, and the
    Newton solve stopped at half of it: the rounded keyframe stays within the tolerance. The step is the
    power of ten at or below that bound, so values that agree to it are written alike on every machine
    (unless one falls within round-off of a grid midpoint); an entry smaller than its step is written 0.
    """
    bound = HOME_QACC_TOLERANCE / (4 * len(jacobian) * np.max(np.abs(jacobian), axis=0))
    return [math.floor(math.log10(b)) for b in bound]
