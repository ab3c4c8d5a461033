"""The Wong snow-contact law in native code: an ``mjcb_passive`` MuJoCo calls without the GIL.

The same ground forces as ``WongContact.evaluate`` and ``WongContact.callback``
(``multibody.contact``) for every ``VehicleSetup``: the point tyre with its
force vertical or along the surface normal, the radial tyre's rays, and with
``drive="torque"`` the traction, rolling resistance, (point tyre, plastic snow)
compaction resistance and the belly's drag along the track. Compiled with numba and installed through
its ctypes pointer, so it runs at native speed and threads (``mujoco.rollout``)
do not serialise on it. It reads everything it needs from a slot of a
per-process context table that ``native_callback`` fills for one ``mjData``:
several simulations may run at once on different threads, each finding its slot
by its ``mjData`` address. A slot holds the addresses of that ``mjData``'s
``xpos``, ``xmat``, ``xaxis``, ``xanchor`` and ``qfrc_passive`` buffers, which MuJoCo
allocates once per ``mjData`` (``mj_makeData``) and keeps for its lifetime, so the
callback reads nothing of the ``mjData`` struct itself and nothing outside
MuJoCo's arrays and the contact's own arrays (sampled track, tyre, ruts,
traction command), which the slot's owner keeps alive and which are only ever
written in place. It writes only ``qfrc_passive`` and its slot's scratch array
(each ray's forces, summed after the rays).

``step_kernel`` is the step loop of plastic and driven runs in native code: per
step ``mj_kinematics``, the contact's outputs at that state (``law`` recording:
per wheel the values of ``WheelForces`` and the radial tyre's columns), the rut
commit with compiled kernels of ``RutMemory.commit`` and ``RutMemory.press``,
the speed controller, and ``mj_step``, which it calls through MuJoCo's C API.
It does what ``stepping._python_steps``, the Python reference, does, in the same
order, so the callback sees one rut and one traction command through all the
stages of a step.

The arithmetic follows numpy's in ``evaluate`` operation by operation: the same
``np.interp`` bracket and formula, numpy's pairwise summation over the radial
tyre's rays, the same order of every product and sum. Elementary functions of the
state (the log of a ray's kappa scale, the point tyre's normal angle) come from the
C library, which may differ from numpy's vectorised ones in the last bit.

The generalised force of the force F = (F_x, 0, F_z) at the wheel centre p is
J^T F over the wheel's joint chain: F . a for a slide joint of world axis a,
(a x (p - anchor)) . F for a hinge; this is what ``mj_applyFT`` computes.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import math
import threading
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np

from snowcontact.params import (
    BARE_GROUND_FRICTION,
    ROLLING_RESISTANCE_COEFFICIENT,
    SNOW_COHESION_PA,
    SNOW_FRICTION_ANGLE_DEG,
)
from snowcontact.tire import MIN_RAY_INCIDENCE

MAX_WHEELS = 4
MAX_CHAIN = 8
"""Joints from the world to a wheel: a driven half-car has travel, heave, pitch, longitudinal, suspension, spin."""
PAIRWISE_BLOCK = 128
"""numpy sums up to this many values in one block of eight running sums and splits longer arrays in two."""
MAX_SLOTS = 64
"""Simulations that may use the compiled contact at the same time in one process."""
SURFACE_BLOCK = 16
"""Samples of the surface whose highest point bounds a radial tyre's ray: a ray whose tip clears it by more than
``RAY_CLEARANCE_M`` does not touch, and is not evaluated (its forces are zero)."""
RAY_CLEARANCE_M = 1e-9
"""Well above the round-off of interpolating the surface, so a skipped ray's overlap is negative in any arithmetic."""

# Context layout of one slot: integers and floats. I_DATA holds the address of the slot's mjData (0: free);
# I_XPOS ... I_QFRC the addresses of its buffers; the other addresses are those of the contact's arrays.
I_DATA, I_WHEELS, I_XPOS, I_XAXIS, I_XANCHOR, I_QFRC, I_SURFACE_X, I_SURFACE_Z, I_SURFACE_N = range(9)
I_RUT, I_RUT_N, I_UNILATERAL, I_MAX_SINKAGE, I_KAPPA, I_LOG_KAPPA_ZW = range(9, 15)
I_SLOPE, I_STRENGTH, I_RADIAL, I_NORMAL, I_TORQUE, I_RAYS = range(15, 21)
I_RAY_SIN, I_RAY_COS, I_RAY_K, I_RAY_AREA, I_COMMAND, I_SCRATCH = range(21, 27)
I_XMAT, I_BELLY_BODY, I_SNOW_TOP, I_MET_RUT0 = range(27, 31)  # belly body -1: no belly
I_OUTPUT = I_MET_RUT0 + MAX_WHEELS  # the output buffer ``law`` writes when it records
I_BLOCK_TOP = I_OUTPUT + 1  # the highest surface of each block of SURFACE_BLOCK samples
I_RUT_FIRST = I_BLOCK_TOP + 1  # the first node the rut (and the met ruts) hold
I_FIELD_ROWS, I_FIELD_N = I_RUT_FIRST + 1, I_RUT_FIRST + 2  # on a snow field: its first strip under the track, strips
I_FIELD_CAPS = I_FIELD_N + 1  # and those strips' z_w per node
I_WHEEL0 = I_FIELD_CAPS + 1
JOINT_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
JOINT_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
WHEEL_STRIDE = 2 + 3 * MAX_CHAIN  # body id, chain length, (dof, joint, type) per chain entry
F_RUT_START, F_RUT_SPACING, F_TIRE_K, F_RADIUS, F_AREA, F_WIDTH = range(6)
F_BELLY_OFFSET, F_BELLY_WIDTH = 6, 9  # the belly point in the body frame (3 floats), its width
OUTPUT_NAMES = ("fx_n", "fz_n", "normal_force_n", "sinkage_m", "motion_resistance_n", "traction_n")
"""What a recording callback writes per wheel (``WheelForces`` attributes), in this order, each as a row of
``wheels`` values; then, for the radial tyre, each wheel's ``rays`` column x and then its ``rays`` column sinkages."""

SLOT_INTS = I_WHEEL0 + MAX_WHEELS * WHEEL_STRIDE
SLOT_FLOATS = 10
_CONTEXT_INT = np.zeros((MAX_SLOTS, SLOT_INTS), dtype=np.int64)
_CONTEXT_FLOAT = np.zeros((MAX_SLOTS, SLOT_FLOATS))
_lock = threading.Lock()
_slots_in_use: dict[int, object] = {}
"""slot -> the arrays its pointers refer to (kept alive while in use)."""

TAN_FRICTION = math.tan(math.radians(SNOW_FRICTION_ANGLE_DEG))
"""tan(phi_s) of ``tire.traction_limit_n``, computed by the same expression."""


@dataclasses.dataclass(frozen=True)
class Kernels:
    """The compiled contact: ``passive`` the ``mjcb_passive`` cfunc; ``law(slot, record, apply)`` its forces
    for a slot's mjData; ``float_pointer`` and ``int_pointer`` the intrinsics that read an address as an array."""

    passive: object
    law: object
    float_pointer: object
    int_pointer: object


@functools.lru_cache(maxsize=1)
def kernels() -> Kernels:
    """Compile the contact once per process (numba; a few seconds)."""
    from numba import carray, cfunc, njit, types
    from numba.extending import get_cython_function_address, intrinsic

    wright_address = get_cython_function_address("scipy.special.cython_special", "__pyx_fuse_1wrightomega")
    wright_omega = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double, ctypes.c_int)(wright_address)
    int_address, float_address = _CONTEXT_INT.ctypes.data, _CONTEXT_FLOAT.ctypes.data
    int_count, float_count, block_size = SLOT_INTS, SLOT_FLOATS, PAIRWISE_BLOCK
    block, ray_clearance = SURFACE_BLOCK, RAY_CLEARANCE_M
    min_incidence, rolling_coefficient = MIN_RAY_INCIDENCE, ROLLING_RESISTANCE_COEFFICIENT
    cohesion_pa, tan_friction, bare_friction = SNOW_COHESION_PA, TAN_FRICTION, BARE_GROUND_FRICTION

    @intrinsic
    def float_pointer(typingctx, address):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

        return types.CPointer(types.float64)(types.int64), codegen

    @intrinsic
    def int_pointer(typingctx, address):
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

        return types.CPointer(types.int64)(types.int64), codegen

    @intrinsic
    def address_of(typingctx, pointer):
        def codegen(context, builder, signature, args):
            return builder.ptrtoint(args[0], context.get_value_type(types.int64))

        return types.int64(types.voidptr), codegen

    @njit(inline="always")
    def bracket(grid_x, count, x):
        """np.interp's bracket on the sampled track: grid_x[j] <= x < grid_x[j + 1] inside it."""
        j = math.floor((x - grid_x[0]) / (grid_x[1] - grid_x[0]))
        j = min(max(j, 0), count - 2)
        while j > 0 and x < grid_x[j]:
            j -= 1
        while j < count - 2 and x >= grid_x[j + 1]:
            j += 1
        return j

    @njit(inline="always")
    def interpolate(grid_x, values, count, x, j):
        """np.interp at x on the sampled track, with the bracket j found once for every array."""
        if x <= grid_x[0]:
            return values[0]
        if x >= grid_x[count - 1]:
            return values[count - 1]
        slope = (values[j + 1] - values[j]) / (grid_x[j + 1] - grid_x[j])
        result = slope * (x - grid_x[j]) + values[j]
        if result != result:  # numpy's fallback for a non-finite slope
            result = values[j]
        return result

    @njit(inline="always")
    def rut_at(address, count, first_node, start, spacing, x):
        """RutMemory.sinkage_at_m: linear between the nodes held, 0 outside them (no rut: count 0)."""
        if count == 0:
            return 0.0
        nodes = carray(float_pointer(address), count)
        position = (x - start) / spacing
        node = math.floor(position)
        index = node - first_node
        if 0 <= index < count - 1:
            fraction = position - node
            return (1.0 - fraction) * nodes[index] + fraction * nodes[index + 1]
        return 0.0

    @njit(inline="always")
    def block_sum(values, start, count):
        """numpy's sum of one block: eight running sums, combined as a tree, then the tail."""
        if count < 8:
            total = 0.0
            for i in range(start, start + count):
                total += values[i]
            return total
        r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
        r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
        blocked = start + count - count % 8
        for i in range(start + 8, blocked, 8):
            r0 += values[i]
            r1 += values[i + 1]
            r2 += values[i + 2]
            r3 += values[i + 3]
            r4 += values[i + 4]
            r5 += values[i + 5]
            r6 += values[i + 6]
            r7 += values[i + 7]
        total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        for i in range(blocked, start + count):
            total += values[i]
        return total

    @njit
    def pairwise(values, start, count):
        """numpy's pairwise sum of values[start : start + count]: blocks, halves rounded to eight."""
        if count <= block_size:
            return block_sum(values, start, count)
        half = count // 2
        half -= half % 8
        return pairwise(values, start, half) + pairwise(values, start + half, count - half)

    @njit(inline="always")
    def pairwise_sum(values, start, count):
        """np.sum of values[start : start + count] over the last axis: add's identity plus the pairwise sum."""
        return 0.0 + pairwise(values, start, count)

    @njit(inline="always")
    def ray(overlap, cos_angle, sin_angle, slope, stiffness, area, snow, rut, tire_k, contact_area, unilateral):
        """tire.ray_forces for one ray: (fx, fz, sinkage, force along the ray)."""
        max_sinkage, kappa, log_term = snow
        incidence = max(cos_angle + slope * sin_angle, min_incidence)
        vertical_rate = stiffness * cos_angle / incidence
        sinkage = 0.0
        if max_sinkage != 0.0:  # bare ground (kappa 1, log term 0): the closed form gives no sinkage
            depth = max_sinkage
            if overlap > 0.0:
                scale = (vertical_rate / tire_k) * (contact_area / area)
                ray_kappa = kappa * scale
                omega = wright_omega(ray_kappa * (max_sinkage - overlap) + (log_term + math.log(scale)), 0)
                depth = min(omega / ray_kappa, max_sinkage)
            sinkage = max_sinkage - depth
        sinkage = max(sinkage, rut)
        compression = overlap - sinkage
        if unilateral:
            compression = max(compression, 0.0)
        fz = vertical_rate * compression
        along = fz / cos_angle
        return -along * sin_angle, fz, sinkage, along

    @njit(inline="always")
    def compaction_work(sinkage, max_sinkage, strength):
        """snow.compaction_work_j_per_m2 at one position."""
        if not max_sinkage > 0.0:
            return 0.0
        u = min(max(1.0 - sinkage / max_sinkage, 0.0), 1.0)
        u_log_u = 0.0 if u == 0.0 else u * math.log(u)
        return strength * max_sinkage * (1.0 - u + u_log_u)

    # One signature: the callback, the step kernel and Python calls share one compiled law (compiling is slow).
    @njit(types.void(types.int64, types.boolean, types.boolean))
    def law(slot, record, apply):
        """The ground forces of the slot's mjData at its current kinematics: added to qfrc_passive when
        ``apply``, written to the output buffer when ``record``."""
        ci = carray(int_pointer(int_address + 8 * int_count * slot), int_count)
        cf = carray(float_pointer(float_address + 8 * float_count * slot), float_count)
        xpos = float_pointer(ci[I_XPOS])
        xaxis = float_pointer(ci[I_XAXIS])
        xanchor = float_pointer(ci[I_XANCHOR])
        qfrc = float_pointer(ci[I_QFRC])
        n = ci[I_SURFACE_N]
        surface_x = carray(float_pointer(ci[I_SURFACE_X]), n)
        surface_z = carray(float_pointer(ci[I_SURFACE_Z]), n)
        surface_slope = carray(float_pointer(ci[I_SLOPE]), n)
        block_top = carray(float_pointer(ci[I_BLOCK_TOP]), (n + block - 1) // block)
        max_sinkages = carray(float_pointer(ci[I_MAX_SINKAGE]), n)
        kappas = carray(float_pointer(ci[I_KAPPA]), n)
        log_terms = carray(float_pointer(ci[I_LOG_KAPPA_ZW]), n)
        rays = ci[I_RAYS]
        ray_sin = carray(float_pointer(ci[I_RAY_SIN]), rays)
        ray_cos = carray(float_pointer(ci[I_RAY_COS]), rays)
        ray_k = carray(float_pointer(ci[I_RAY_K]), rays)
        ray_area = carray(float_pointer(ci[I_RAY_AREA]), rays)
        rut_address, rut_n, rut_first = ci[I_RUT], ci[I_RUT_N], ci[I_RUT_FIRST]
        rut_start, rut_spacing = cf[F_RUT_START], cf[F_RUT_SPACING]
        unilateral = ci[I_UNILATERAL] != 0
        tire_k, radius, contact_area = cf[F_TIRE_K], cf[F_RADIUS], cf[F_AREA]
        scratch = carray(float_pointer(ci[I_SCRATCH]), 3 * rays)  # each ray's fx, fz and loaded column area
        belly_share = 0.0
        belly = ci[I_BELLY_BODY]
        if ci[I_TORQUE] != 0 and belly >= 0:
            # WongContact.belly_drag_n at the belly point, shared by the wheels.
            xmat = float_pointer(ci[I_XMAT])
            ox, oy, oz = cf[F_BELLY_OFFSET], cf[F_BELLY_OFFSET + 1], cf[F_BELLY_OFFSET + 2]
            m = 9 * belly
            belly_x = xpos[3 * belly] + ((xmat[m] * ox + xmat[m + 1] * oy) + xmat[m + 2] * oz)
            belly_z = xpos[3 * belly + 2] + ((xmat[m + 6] * ox + xmat[m + 7] * oy) + xmat[m + 8] * oz)
            jb = bracket(surface_x, n, belly_x)
            snow_top = carray(float_pointer(ci[I_SNOW_TOP]), n)
            penetration = max(interpolate(surface_x, snow_top, n, belly_x, jb) - belly_z, 0.0)
            belly_sinkage = interpolate(surface_x, max_sinkages, n, belly_x, jb)
            strength = interpolate(surface_x, carray(float_pointer(ci[I_STRENGTH]), n), n, belly_x, jb)
            work = compaction_work(min(penetration, belly_sinkage), belly_sinkage, strength)
            belly_share = cf[F_BELLY_WIDTH] * work / ci[I_WHEELS]
        wheels = ci[I_WHEELS]
        columns = 6 * wheels  # where the radial tyre's columns start in the output
        out = carray(float_pointer(ci[I_OUTPUT]), columns + 2 * wheels * rays)
        for wheel in range(wheels):
            base = I_WHEEL0 + wheel * WHEEL_STRIDE
            body = ci[base]
            x, y, z = xpos[3 * body], xpos[3 * body + 1], xpos[3 * body + 2]
            # np.interp on the sampled surface: same bracket, same formula.
            j = bracket(surface_x, n, x)
            max_sinkage = interpolate(surface_x, max_sinkages, n, x, j)
            if ci[I_RADIAL] != 0:
                deepest = -math.inf
                for i in range(rays):
                    sin_angle, cos_angle = ray_sin[i], ray_cos[i]
                    tip_x = x + radius * sin_angle
                    jt = bracket(surface_x, n, tip_x)
                    tip_z = z - radius * cos_angle
                    if tip_z > max(block_top[jt // block], block_top[(jt + 1) // block]) + ray_clearance:
                        # Clear of the surface: what ray() gives for a negative overlap, without evaluating it.
                        scratch[i], scratch[rays + i], scratch[2 * rays + i] = -0.0 * sin_angle, 0.0, 0.0
                        if record:
                            out[columns + wheel * rays + i] = tip_x
                            out[columns + (wheels + wheel) * rays + i] = math.nan
                        continue
                    overlap = interpolate(surface_x, surface_z, n, tip_x, jt) - tip_z
                    slope = interpolate(surface_x, surface_slope, n, tip_x, jt)
                    incidence = max(cos_angle + slope * sin_angle, min_incidence)
                    column_x = tip_x - max(overlap, 0.0) / incidence * sin_angle
                    jc = bracket(surface_x, n, column_x)
                    snow = (
                        interpolate(surface_x, max_sinkages, n, column_x, jc),
                        interpolate(surface_x, kappas, n, column_x, jc),
                        interpolate(surface_x, log_terms, n, column_x, jc),
                    )
                    rut = rut_at(rut_address, rut_n, rut_first, rut_start, rut_spacing, column_x)
                    fx_i, fz_i, sinkage_i, _ = ray(
                        overlap,
                        cos_angle,
                        sin_angle,
                        slope,
                        ray_k[i],
                        ray_area[i],
                        snow,
                        rut,
                        tire_k,
                        contact_area,
                        unilateral,
                    )
                    scratch[i], scratch[rays + i] = fx_i, fz_i
                    scratch[2 * rays + i] = ray_area[i] if fz_i > 0.0 else 0.0
                    if fz_i > 0.0:
                        deepest = max(deepest, sinkage_i)
                    if record:
                        out[columns + wheel * rays + i] = column_x
                        out[columns + (wheels + wheel) * rays + i] = sinkage_i if fz_i > 0.0 else math.nan
                ray_fx, fz = pairwise_sum(scratch, 0, rays), pairwise_sum(scratch, rays, rays)
                normal = math.hypot(ray_fx, fz)
                area = pairwise_sum(scratch, 2 * rays, rays)
                # The deepest loaded column; a wheel in the air stands over the rut under its centre.
                if math.isfinite(deepest):
                    sinkage = deepest
                else:
                    sinkage = rut_at(rut_address, rut_n, rut_first, rut_start, rut_spacing, x)
            else:
                overlap = interpolate(surface_x, surface_z, n, x, j) - (z - radius)
                if ci[I_NORMAL] != 0:
                    angle = math.atan(interpolate(surface_x, surface_slope, n, x, j))
                    cos_angle, sin_angle, slope = math.cos(angle), math.sin(angle), math.tan(angle)
                else:
                    cos_angle, sin_angle, slope = 1.0, 0.0, 0.0
                snow = (
                    max_sinkage,
                    interpolate(surface_x, kappas, n, x, j),
                    interpolate(surface_x, log_terms, n, x, j),
                )
                rut = rut_at(rut_address, rut_n, rut_first, rut_start, rut_spacing, x)
                ray_fx, fz, sinkage, normal = ray(
                    overlap,
                    cos_angle,
                    sin_angle,
                    slope,
                    ray_k[0],
                    ray_area[0],
                    snow,
                    rut,
                    tire_k,
                    contact_area,
                    unilateral,
                )
                area = contact_area if fz > 0.0 else 0.0
            fx = ray_fx
            loaded = max(normal, 0.0)
            rolling = rolling_coefficient * loaded
            resistance = rolling
            if rut_n > 0 and (record or (ci[I_TORQUE] != 0 and ci[I_RADIAL] == 0)):
                # Bekker's compaction resistance of the snow this wheel presses anew (recorded for both tyres).
                met = rut_at(ci[I_MET_RUT0 + wheel], rut_n, rut_first, rut_start, rut_spacing, x)
                strength = interpolate(surface_x, carray(float_pointer(ci[I_STRENGTH]), n), n, x, j)
                pressed = compaction_work(sinkage, max_sinkage, strength)
                already = compaction_work(met, max_sinkage, strength)
                resistance = resistance + cf[F_WIDTH] * max(pressed - already, 0.0)
            traction = 0.0
            if ci[I_TORQUE] != 0:
                shear = area * cohesion_pa + loaded * tan_friction
                if not loaded > 0.0:  # a wheel in the air has no traction
                    shear = 0.0
                limit = shear if max_sinkage > 0.0 else bare_friction * loaded
                command = float_pointer(ci[I_COMMAND])[wheel]
                traction = min(max(command, -limit), limit)
                # The radial tyre's rays push back on what they compact: it applies its rolling resistance only.
                applied = rolling if ci[I_RADIAL] != 0 else resistance
                if belly >= 0:
                    resistance = resistance + belly_share
                    applied = applied + belly_share
                fx = ray_fx + traction - applied
            if record:
                out[wheel] = fx
                out[wheels + wheel] = fz
                out[2 * wheels + wheel] = normal
                out[3 * wheels + wheel] = sinkage
                out[4 * wheels + wheel] = resistance
                out[5 * wheels + wheel] = traction
            if not apply:
                continue
            for k in range(ci[base + 1]):
                dof, joint, kind = ci[base + 2 + 3 * k], ci[base + 3 + 3 * k], ci[base + 4 + 3 * k]
                ax, ay, az = xaxis[3 * joint], xaxis[3 * joint + 1], xaxis[3 * joint + 2]
                if kind == JOINT_SLIDE:
                    qfrc[dof] += fx * ax + fz * az
                else:  # hinge: (a x (p - anchor)) . F
                    rx = x - xanchor[3 * joint]
                    ry = y - xanchor[3 * joint + 1]
                    rz = z - xanchor[3 * joint + 2]
                    qfrc[dof] += fx * (ay * rz - az * ry) + fz * (ax * ry - ay * rx)

    @cfunc(types.void(types.voidptr, types.voidptr), nopython=True)
    def passive(model, data):
        address = address_of(data)
        table = carray(int_pointer(int_address), MAX_SLOTS * int_count)
        # Every slot of this mjData (one per track of wheels); none for an mjData no contact was installed for.
        for slot in range(MAX_SLOTS):
            if table[slot * int_count + I_DATA] == address:
                law(slot, False, True)

    return Kernels(passive, law, float_pointer, int_pointer)


def _wheel_chain(mj_model: mujoco.MjModel, body_id: int) -> list[tuple[int, int, int]]:
    """(dof, joint, type) of every slide or hinge joint from the world to this body."""
    chain = []
    while body_id > 0:
        start, count = mj_model.body_jntadr[body_id], mj_model.body_jntnum[body_id]
        for joint in range(start, start + count):
            kind = int(mj_model.jnt_type[joint])
            if kind not in (JOINT_SLIDE, JOINT_HINGE):
                raise ValueError(f"compiled contact supports slide and hinge joints only, not joint {joint}")
            chain.append((int(mj_model.jnt_dofadr[joint]), joint, kind))
        body_id = mj_model.body_parentid[body_id]
    if len(chain) > MAX_CHAIN:
        raise ValueError(f"wheel chain of {len(chain)} joints exceeds {MAX_CHAIN}")
    return chain[::-1]


class Slot:
    """One simulation's slot: ``record`` writes the contact's outputs at the current state (the values of
    ``WongContact.evaluate`` without calling it); ``refresh`` follows the contact's moved track window."""

    def __init__(self, slot: int, output: np.ndarray, block_top: np.ndarray, wheels: int, rays: int, radial: bool):
        self.slot, self.output, self.block_top = slot, output, block_top
        self.wheels, self.rays, self.radial = wheels, rays, radial

    def record(self, mj_model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, ...]:
        """(fx, fz, normal force, sinkage, motion resistance, traction), each of shape (wheels,), then for the
        radial tyre column x and column sinkage (NaN: not loaded), (wheels, rays); ``mj_kinematics`` first."""
        mujoco.mj_kinematics(mj_model, data)
        kernels().law(self.slot, True, False)
        wheels, rays = self.wheels, self.rays
        rows = len(OUTPUT_NAMES) * wheels
        values = tuple(self.output[:rows].reshape(len(OUTPUT_NAMES), wheels).copy())
        if not self.radial:
            return values
        columns = self.output[rows:].reshape(2, wheels, rays).copy()
        return (*values, columns[0], columns[1])

    def refresh(self, contact) -> None:
        """After ``WongContact.follow``: the window's arrays changed in place, the ruts hold other nodes."""
        self.block_top[:] = _block_tops(contact.window.virgin_surface_m)
        if contact.ruts.rut is not None:
            _CONTEXT_INT[self.slot, I_RUT_FIRST] = contact.ruts.rut.first_node


def _block_tops(surface_m: np.ndarray) -> np.ndarray:
    """The highest surface of each block of ``SURFACE_BLOCK`` samples."""
    return np.maximum.reduceat(surface_m, np.arange(0, surface_m.size, SURFACE_BLOCK))


@contextlib.contextmanager
def native_callback(
    contact, mj_model: mujoco.MjModel, data: mujoco.MjData | Sequence[mujoco.MjData]
) -> Iterator[tuple[Slot, ...]]:
    """Give each ``data`` a context slot filled from a ``WongContact``; make sure the callback is installed.

    Pass the per-thread datas of a ``mujoco.rollout`` to run it on several
    threads. Several simulations may hold slots at once; the process-wide
    ``mjcb_passive`` is installed with the first slot and removed with the
    last, also when an exception flies. The ruts and the traction command are
    shared and only read: the run loop writes them in place between steps.
    Yields one ``Slot`` per data, which records its outputs.
    """
    datas = [data] if isinstance(data, mujoco.MjData) else list(data)
    if len(contact.wheel_body_ids) > MAX_WHEELS:
        raise ValueError(f"at most {MAX_WHEELS} wheels")
    function = kernels().passive
    with _lock:
        free = [slot for slot in range(MAX_SLOTS) if slot not in _slots_in_use]
        if len(free) < len(datas):
            raise RuntimeError(f"more than {MAX_SLOTS} simultaneous compiled snow contacts")
        if not _slots_in_use and mujoco.get_mjcb_passive() is not None:
            raise RuntimeError("another mjcb_passive callback is installed; remove it first")
        slots = free[: len(datas)]
        # _fill_slot may refuse the model: nothing is registered before every slot is filled.
        kept = [_fill_slot(slot, contact, mj_model, one) for slot, one in zip(slots, datas, strict=True)]
        handles = []
        for slot, one, (arrays, output, block_top) in zip(slots, datas, kept, strict=True):
            _slots_in_use[slot] = (arrays, one)
            _CONTEXT_INT[slot, I_DATA] = one._address  # last: the slot is live from here
            radial = contact.setup.tire_model == "radial"
            wheels, rays = len(contact.wheel_body_ids), contact.tire.ray_count
            handles.append(Slot(slot, output, block_top, wheels, rays, radial))
        if mujoco.get_mjcb_passive() is None:
            mujoco.set_mjcb_passive(function.ctypes)
    try:
        yield tuple(handles)
    finally:
        with _lock:
            for slot in slots:
                _CONTEXT_INT[slot, I_DATA] = 0
                del _slots_in_use[slot]
            if not _slots_in_use:
                mujoco.set_mjcb_passive(None)


def _check_float64(name: str, values: np.ndarray, size: int) -> int:
    """The address of ``values``, which the native code reads as ``size`` contiguous float64s."""
    if values.dtype != np.float64 or not values.flags.c_contiguous or values.size != size:
        raise ValueError(f"{name} must be a contiguous float64 array of {size} values")
    return values.ctypes.data


def _fill_slot(slot: int, contact, mj_model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
    """Fill one slot from a ``WongContact`` for ``data``; return (the arrays its addresses point into, its output
    buffer, its surface block tops)."""
    window, ruts, tire, setup = contact.window, contact.ruts, contact.tire, contact.setup
    track = window.track
    wheels = len(contact.wheel_body_ids)
    # The native code reads surface_n float64s from each address: make sure that is what is there.
    for values in (
        window.surface_x_m,
        window.surface_slope,
        window.strength_pa,
        *(getattr(track, f.name) for f in dataclasses.fields(track)),
    ):
        if values.dtype != np.float64 or not values.flags.c_contiguous or values.size != window.surface_x_m.size:
            raise ValueError("the sampled track must be contiguous float64 arrays of one length")
    # The same numpy calls as evaluate's: the same values, bit for bit.
    ray_sin, ray_cos = np.sin(tire.angle_rad), np.cos(tire.angle_rad)
    ci, cf = _CONTEXT_INT[slot], _CONTEXT_FLOAT[slot]
    ci[:] = 0
    cf[:] = 0.0
    ci[I_WHEELS] = wheels
    ci[I_XPOS], ci[I_XAXIS] = data.xpos.ctypes.data, data.xaxis.ctypes.data
    ci[I_XANCHOR], ci[I_QFRC] = data.xanchor.ctypes.data, data.qfrc_passive.ctypes.data
    ci[I_SURFACE_X], ci[I_SURFACE_Z] = window.surface_x_m.ctypes.data, window.virgin_surface_m.ctypes.data
    ci[I_SURFACE_N] = window.surface_x_m.size
    ci[I_SLOPE], ci[I_STRENGTH] = window.surface_slope.ctypes.data, window.strength_pa.ctypes.data
    block_top = _block_tops(window.virgin_surface_m)
    ci[I_BLOCK_TOP] = block_top.ctypes.data
    kept = [window.surface_x_m, window.surface_slope, window.strength_pa, track, ray_sin, ray_cos, tire, block_top]
    if ruts.rut is not None:
        rut = ruts.rut
        count = rut.sinkage_nodes_m.size
        ci[I_RUT], ci[I_RUT_N] = _check_float64("the rut's nodes", rut.sinkage_nodes_m, count), count
        cf[F_RUT_START], cf[F_RUT_SPACING] = rut.start_m, rut.spacing_m
        ci[I_RUT_FIRST] = rut.first_node
        if len(ruts.met_ruts) != wheels:
            raise ValueError("one met rut per wheel")
        for wheel, met in enumerate(ruts.met_ruts):
            if (met.start_m, met.spacing_m, met.first_node) != (rut.start_m, rut.spacing_m, rut.first_node):
                raise ValueError("the met ruts must lie on the rut's nodes")
            ci[I_MET_RUT0 + wheel] = _check_float64("a met rut's nodes", met.sinkage_nodes_m, count)
        kept += [rut, rut.sinkage_nodes_m, *ruts.met_ruts, *(met.sinkage_nodes_m for met in ruts.met_ruts)]
        for strip in ruts.field_strips:
            if (strip.start_m, strip.spacing_m, strip.first_node) != (rut.start_m, rut.spacing_m, rut.first_node):
                raise ValueError("the snow field's strips must lie on the rut's nodes")
        addresses = [_check_float64("a strip's nodes", strip.sinkage_nodes_m, count) for strip in ruts.field_strips]
        # The strips under a track are consecutive rows of the field's grid: the native code reads them as one.
        if addresses and addresses != [addresses[0] + 8 * count * i for i in range(len(addresses))]:
            raise ValueError("the snow field's strips under a track must be consecutive rows of its grid")
        ci[I_FIELD_ROWS], ci[I_FIELD_N] = (addresses[0] if addresses else 0), len(addresses)
        kept += [strip.sinkage_nodes_m for strip in ruts.field_strips]
        if addresses:
            ci[I_FIELD_CAPS] = _check_float64("the strips' z_w", ruts.field_caps_m, len(addresses) * count)
            kept.append(ruts.field_caps_m)
    ci[I_UNILATERAL] = int(contact.unilateral)
    ci[I_MAX_SINKAGE], ci[I_KAPPA] = track.max_sinkage_m.ctypes.data, track.kappa_per_m.ctypes.data
    ci[I_LOG_KAPPA_ZW] = track.log_kappa_max_sinkage.ctypes.data
    ci[I_RADIAL] = int(setup.tire_model == "radial")
    ci[I_NORMAL] = int(setup.contact_force == "normal")
    ci[I_TORQUE] = int(setup.drive == "torque")
    ci[I_RAYS] = tire.ray_count
    ci[I_RAY_SIN], ci[I_RAY_COS] = ray_sin.ctypes.data, ray_cos.ctypes.data
    scratch = np.zeros(3 * tire.ray_count)  # this slot's own: one mjData, one thread at a time
    ci[I_SCRATCH] = scratch.ctypes.data
    kept.append(scratch)
    ci[I_RAY_K] = _check_float64("the rays' stiffness", tire.stiffness_n_per_m, tire.ray_count)
    ci[I_RAY_AREA] = _check_float64("the rays' column area", tire.column_area_m2, tire.ray_count)
    ci[I_COMMAND] = _check_float64("the traction command", contact.traction_command_n, wheels)
    kept.append(contact.traction_command_n)
    cf[F_TIRE_K], cf[F_RADIUS] = contact.tire_stiffness_n_per_m, tire.radius_m
    cf[F_AREA], cf[F_WIDTH] = contact.contact_area_m2, contact.tire_width_m
    ci[I_XMAT], ci[I_BELLY_BODY] = data.xmat.ctypes.data, -1
    output = np.zeros(len(OUTPUT_NAMES) * wheels + 2 * wheels * tire.ray_count)  # written by law(record=True)
    ci[I_OUTPUT] = output.ctypes.data
    belly_body_id = getattr(contact, "belly_body_id", None)  # the belly drags in driven runs only
    if belly_body_id is not None:
        ci[I_BELLY_BODY] = belly_body_id
        ci[I_SNOW_TOP] = _check_float64("the snow top", window.snow_top_m, window.surface_x_m.size)
        offset = np.asarray(contact.belly_offset_m, dtype=float)
        cf[F_BELLY_OFFSET : F_BELLY_OFFSET + 3] = offset
        cf[F_BELLY_WIDTH] = contact.belly_width_m
        kept.append(window.snow_top_m)
    for wheel, body_id in enumerate(contact.wheel_body_ids):
        base = I_WHEEL0 + wheel * WHEEL_STRIDE
        chain = _wheel_chain(mj_model, int(body_id))
        ci[base], ci[base + 1] = body_id, len(chain)
        for k, entry in enumerate(chain):
            ci[base + 2 + 3 * k : base + 5 + 3 * k] = entry
    kept.append(output)
    return tuple(kept), output, block_top


@functools.lru_cache(maxsize=1)
def rut_kernels():
    """``RutMemory.commit`` and ``RutMemory.press`` on the node arrays of ruts on one layout, the rows of
    ``nodes`` (rows, nodes held), compiled (numba): the same arithmetic node by node (``press``: ``np.interp``'s
    bracket and formula), so the same nodes; each node's pressed sinkage is computed once for all rows."""
    from numba import njit

    @njit
    def deepen(nodes, i, value):
        for row in range(nodes.shape[0]):
            if not nodes[row, i] >= value and nodes[row, i] == nodes[row, i]:  # np.maximum: the deeper, NaN if either
                nodes[row, i] = value

    @njit
    def commit_nodes(nodes, first_node, start, spacing, x0, x1, sinkage0, sinkage1):
        """Returns the (first, last) node numbers pressed; last < first if none."""
        if x1 < x0:
            x0, x1, sinkage0, sinkage1 = x1, x0, sinkage1, sinkage0
        first = max(math.floor((x0 - start) / spacing) + 1, first_node)
        last = min(math.floor((x1 - start) / spacing), first_node + nodes.shape[1] - 1)
        span = x1 - x0
        for k in range(first, last + 1):
            node_x = start + spacing * float(k)
            weight = (node_x - x0) / span if span > 0 else 1.0
            deepen(nodes, k - first_node, sinkage0 + weight * (sinkage1 - sinkage0))
        return first, last

    @njit
    def press_nodes(nodes, first_node, start, spacing, column_x, column_sinkage):
        """Press the loaded (finite-sinkage) columns, taken in order of x (a stable sort, as ``press``); returns
        the (first, last) node numbers pressed, last < first if none."""
        count = 0
        for i in range(column_x.size):
            if math.isfinite(column_sinkage[i]):
                count += 1
        if count == 0:
            return 0, -1
        xp, fp = np.empty(count), np.empty(count)
        count = 0
        for i in range(column_x.size):
            if math.isfinite(column_sinkage[i]):
                xp[count], fp[count] = column_x[i], column_sinkage[i]
                count += 1
        for i in range(count - 1):
            if not xp[i + 1] >= xp[i]:
                order = np.argsort(xp, kind="mergesort")
                xp, fp = xp[order], fp[order]
                break
        first = max(math.ceil((xp[0] - start) / spacing), first_node)
        last = min(math.floor((xp[count - 1] - start) / spacing), first_node + nodes.shape[1] - 1)
        j = 0
        for k in range(first, last + 1):
            x = start + spacing * float(k)
            if x < xp[0]:
                value = fp[0]
            elif x >= xp[count - 1]:
                value = fp[count - 1]
            else:
                while xp[j + 1] <= x:  # np.interp's bracket: the last column at or before x
                    j += 1
                if xp[j] == x:
                    value = fp[j]
                else:
                    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
                    value = slope * (x - xp[j]) + fp[j]
                    if value != value:
                        value = slope * (x - xp[j + 1]) + fp[j + 1]
                        if value != value and fp[j] == fp[j + 1]:
                            value = fp[j]
            deepen(nodes, k - first_node, value)
        return first, last

    return commit_nodes, press_nodes


RUNNING, ENDED, STUCK, WARNED, MOVE = range(5)
"""How ``step_kernel`` returned: its rows are full; the run reached its end or its vehicle stopped (the last row
is the state it stopped at, not stepped from, and has no sensor values); an ``mj_step`` raised a MuJoCo warning;
the front wheel passed ``F_MOVE_AT`` (``TrackWindow.move_at_m``): the track window must move before the next step."""
I_STEP, I_STEPS, I_LAST_STEP, I_TRAVEL_DOF, I_DRIVEN, I_HAS_PREVIOUS = range(6)
"""Layout of the loop's integer state."""
F_TIME, F_DT, F_END, F_TARGET, F_PROPORTIONAL, F_INTEGRAL_GAIN, F_FORCE_LIMIT, F_INTEGRAL, F_MOVE_AT = range(9)
"""Layout of the loop's float state (the controller's gains and integral as in ``drive.SpeedController``)."""


def _mujoco_function(name: str):
    """A function of MuJoCo's C library taking (const mjModel*, mjData*), as a ctypes object numba can call.

    The library is the one the ``mujoco`` package loaded, so its ``mjcb_passive`` is the one installed.
    """
    import glob
    import os

    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*")))
    if not found:
        raise RuntimeError(f"MuJoCo's C library was not found beside {mujoco.__file__}")
    function = getattr(ctypes.CDLL(found[0]), name)
    function.argtypes, function.restype = [ctypes.c_void_p, ctypes.c_void_p], None
    return function


@functools.lru_cache(maxsize=1)
def step_kernel():
    """Compile the step loop once per process: ``run(model_address, data_address, slots, qpos, qvel, sensordata,
    warnings, ints, floats, previous, time, qpos_rows, qvel_rows, sensor_rows, output_rows) -> (rows, status)``.

    ``slots`` (int64, one per track of wheels, each a ``WongContact``) hold the wheels, slot after slot.
    It steps from the state in ``data`` until its rows are full or the run ends, keeping its state in ``ints``
    and ``floats`` (``I_*``, ``F_*``) and each wheel's last x and sinkage in ``previous`` (2, wheels), so that
    the next call goes on where it stopped. Per step, in the order of the Python reference: the contact's
    outputs at the state (rows of ``results.OUTPUTS``: normal force, sinkage, fx, motion resistance,
    traction; shape (rows, 5, wheels)), the rut commit over the step
    just completed, the driver's next command, ``mj_step``, whose sensor values are those of the state it
    started from. Time advances as MuJoCo advances it (``time + timestep``).
    """
    from numba import carray, njit

    from snowcontact.drive import pi_step

    compiled = kernels()
    law, float_pointer, int_pointer = compiled.law, compiled.float_pointer, compiled.int_pointer
    commit_nodes, press_nodes = rut_kernels()
    controller = njit(pi_step)
    mj_kinematics, mj_step = _mujoco_function("mj_kinematics"), _mujoco_function("mj_step")
    int_address, int_count, float_address, float_count = (
        _CONTEXT_INT.ctypes.data,
        SLOT_INTS,
        _CONTEXT_FLOAT.ctypes.data,
        SLOT_FLOATS,
    )

    @njit
    def press(ci, cf, wheel, wheels, previous, x, out, address, rows):
        """One wheel's press of the step just completed into ``rows`` node arrays from ``address`` on: its span."""
        rays = ci[I_RAYS]
        nodes = carray(float_pointer(address), (rows, ci[I_RUT_N]))
        first_node, start, spacing = ci[I_RUT_FIRST], cf[F_RUT_START], cf[F_RUT_SPACING]
        if ci[I_RADIAL] != 0:
            first = 6 * wheels + wheel * rays
            column_x = out[first : first + rays]
            column_sinkage = out[first + wheels * rays : first + (wheels + 1) * rays]
            return press_nodes(nodes, first_node, start, spacing, column_x, column_sinkage)
        sinkage = out[3 * wheels + wheel]
        return commit_nodes(nodes, first_node, start, spacing, previous[0, wheel], x, previous[1, wheel], sinkage)

    @njit
    def commit(ci, cf, wheels, previous, xpos, out):
        """``TrackRuts.commit`` of the step just completed: each wheel presses the rut and the ruts the
        wheels behind it meet, or on a snow field the strips under it, whose mean those then take."""
        strips = ci[I_FIELD_N]
        if strips == 0:
            for wheel in range(wheels):
                x = xpos[3 * ci[I_WHEEL0 + wheel * WHEEL_STRIDE]]
                for behind in range(wheel, wheels):
                    address = ci[I_RUT] if behind == wheel else ci[I_MET_RUT0 + behind]
                    press(ci, cf, wheel, wheels, previous, x, out, address, 1)
            return
        grid = carray(float_pointer(ci[I_FIELD_ROWS]), (strips, ci[I_RUT_N]))
        caps = carray(float_pointer(ci[I_FIELD_CAPS]), (strips, ci[I_RUT_N]))
        for wheel in range(wheels):
            x = xpos[3 * ci[I_WHEEL0 + wheel * WHEEL_STRIDE]]
            first, last = press(ci, cf, wheel, wheels, previous, x, out, ci[I_FIELD_ROWS], strips)
            if last < first:
                continue
            lo, hi = first - ci[I_RUT_FIRST], last - ci[I_RUT_FIRST] + 1
            for row in range(strips):  # np.minimum: no strip deeper than its own z_w
                for i in range(lo, hi):
                    if not grid[row, i] <= caps[row, i] and grid[row, i] == grid[row, i]:
                        grid[row, i] = caps[row, i]
            # snow.footprint_mean_m, in its order.
            for behind in range(wheel, wheels):
                address = ci[I_RUT] if behind == wheel else ci[I_MET_RUT0 + behind]
                target = carray(float_pointer(address), ci[I_RUT_N])
                for i in range(lo, hi):
                    total = 0.0
                    for row in range(1, strips):
                        total += grid[row, i] - grid[0, i]
                    target[i] = grid[0, i] + total / strips

    @njit
    def slot_ints(slot):
        return carray(int_pointer(int_address + 8 * int_count * slot), int_count)

    @njit
    def slot_out(slot):
        ci = slot_ints(slot)
        return carray(float_pointer(ci[I_OUTPUT]), 6 * ci[I_WHEELS] + 2 * ci[I_WHEELS] * ci[I_RAYS])

    @njit
    def run(model, data, slots, qpos, qvel, sensordata, warnings, ints, floats, previous, time, qpos_rows,
            qvel_rows, sensor_rows, output_rows):  # fmt: skip
        all_wheels = previous.shape[1]
        for row in range(time.size):
            if ints[I_HAS_PREVIOUS] != 0 and previous[0, 0] > floats[F_MOVE_AT]:
                return row, MOVE
            mj_kinematics(model, data)
            time[row] = floats[F_TIME]
            qpos_rows[row, :] = qpos
            qvel_rows[row, :] = qvel
            first = 0  # the slot's first wheel among all
            for slot in slots:
                law(slot, True, False)
                ci = slot_ints(slot)
                cf = carray(float_pointer(float_address + 8 * float_count * slot), float_count)
                wheels, out = ci[I_WHEELS], slot_out(slot)
                xpos = carray(float_pointer(ci[I_XPOS]), 3 * (ci[I_WHEEL0 + (wheels - 1) * WHEEL_STRIDE] + 1))
                for wheel in range(wheels):
                    output_rows[row, 0, first + wheel] = out[2 * wheels + wheel]
                    output_rows[row, 1, first + wheel] = out[3 * wheels + wheel]
                    output_rows[row, 2, first + wheel] = out[wheel]
                    output_rows[row, 3, first + wheel] = out[4 * wheels + wheel]
                    output_rows[row, 4, first + wheel] = out[5 * wheels + wheel]
                mine = previous[:, first : first + wheels]
                if ints[I_HAS_PREVIOUS] != 0 and ci[I_RUT_N] > 0:
                    commit(ci, cf, wheels, mine, xpos, out)
                for wheel in range(wheels):
                    mine[0, wheel] = xpos[3 * ci[I_WHEEL0 + wheel * WHEEL_STRIDE]]
                    mine[1, wheel] = out[3 * wheels + wheel]
                first += wheels
            ints[I_HAS_PREVIOUS] = 1
            step = ints[I_STEP]
            if ints[I_DRIVEN] != 0:
                if previous[0, 0] >= floats[F_END]:
                    return row + 1, ENDED
                speed = qvel[ints[I_TRAVEL_DOF]]
                if speed <= 0.0 or step == ints[I_LAST_STEP]:
                    return row + 1, STUCK
                saturated = False
                for slot in slots:
                    ci, out = slot_ints(slot), slot_out(slot)
                    command = carray(float_pointer(ci[I_COMMAND]), ci[I_WHEELS])
                    for wheel in range(ci[I_WHEELS]):
                        if abs(out[5 * ci[I_WHEELS] + wheel]) < abs(command[wheel]) - 1e-9:
                            saturated = True
                per_wheel, floats[F_INTEGRAL] = controller(
                    floats[F_TARGET],
                    floats[F_PROPORTIONAL],
                    floats[F_INTEGRAL_GAIN],
                    all_wheels,
                    floats[F_FORCE_LIMIT],
                    floats[F_INTEGRAL],
                    speed,
                    floats[F_DT],
                    saturated,
                )
                for slot in slots:
                    ci = slot_ints(slot)
                    carray(float_pointer(ci[I_COMMAND]), ci[I_WHEELS])[:] = per_wheel
            elif step == ints[I_STEPS]:
                return row + 1, ENDED
            mj_step(model, data)
            for counter in warnings:
                if counter != 0:
                    return row + 1, WARNED
            sensor_rows[row, :] = sensordata
            floats[F_TIME] = floats[F_TIME] + floats[F_DT]
            ints[I_STEP] = step + 1
        return time.size, RUNNING

    return run
