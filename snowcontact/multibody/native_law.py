"""The Wong snow-contact law in native code: an ``mjcb_passive`` MuJoCo calls without the GIL.

The same contact law as ``WongContact.callback`` (``multibody.simulation``),
compiled with numba and installed through its ctypes pointer, so it runs at
native speed and threads (``mujoco.rollout``) do not serialise on it. It reads
everything it needs from a slot of a per-process context table that
``native_callback`` fills for one ``mjData``: several simulations may run at once
on different threads, each finding its slot by its ``mjData`` address. A slot
holds the addresses of that ``mjData``'s ``xpos``, ``xaxis``, ``xanchor`` and
``qfrc_passive`` buffers, which MuJoCo allocates once per ``mjData`` and keeps for
its lifetime (model-notes section 12), so the callback reads nothing of the
``mjData`` struct itself and nothing outside MuJoCo's arrays. It writes only
``qfrc_passive``: no side effects beyond MuJoCo's own buffer.

The generalised force of a vertical tyre force F at the wheel centre p is
J^T F over the wheel's joint chain: F a_z for a slide joint of world axis a,
F (a x (p - anchor))_z for a hinge; this is what ``mj_applyFT`` computes.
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

MAX_WHEELS = 4
MAX_CHAIN = 8
MAX_SLOTS = 64
"""Simulations that may use the compiled contact at the same time in one process."""

# Context layout of one slot: integers and floats. I_DATA holds the address of the slot's mjData (0: free);
# I_XPOS ... I_QFRC the addresses of its buffers.
I_DATA, I_WHEELS, I_XPOS, I_XAXIS, I_XANCHOR, I_QFRC, I_SURFACE_X, I_SURFACE_Z, I_SURFACE_N = range(9)
I_RUT, I_RUT_N, I_UNILATERAL, I_MAX_SINKAGE, I_KAPPA, I_LOG_KAPPA_ZW, I_WHEEL0 = 9, 10, 11, 12, 13, 14, 15
JOINT_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
JOINT_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
WHEEL_STRIDE = 2 + 3 * MAX_CHAIN  # body id, chain length, (dof, joint, type) per chain entry
F_RUT_START, F_RUT_SPACING, F_TIRE_K, F_RADIUS = range(4)

SLOT_INTS = I_WHEEL0 + MAX_WHEELS * WHEEL_STRIDE
SLOT_FLOATS = 8
_CONTEXT_INT = np.zeros((MAX_SLOTS, SLOT_INTS), dtype=np.int64)
_CONTEXT_FLOAT = np.zeros((MAX_SLOTS, SLOT_FLOATS))
_lock = threading.Lock()
_slots_in_use: dict[int, object] = {}
"""slot -> the arrays its pointers refer to (kept alive while in use)."""


@functools.lru_cache(maxsize=1)
def passive_cfunc():
    """Compile the callback once per process (numba; about a second)."""
    from numba import carray, cfunc, njit, types
    from numba.extending import get_cython_function_address, intrinsic

    wright_address = get_cython_function_address("scipy.special.cython_special", "__pyx_fuse_1wrightomega")
    wright_omega = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double, ctypes.c_int)(wright_address)
    int_address, float_address = _CONTEXT_INT.ctypes.data, _CONTEXT_FLOAT.ctypes.data
    int_count, float_count = SLOT_INTS, SLOT_FLOATS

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

    @cfunc(types.void(types.voidptr, types.voidptr), nopython=True)
    def passive(model, data):
        address = address_of(data)
        table = carray(int_pointer(int_address), MAX_SLOTS * int_count)
        slot = -1
        for candidate in range(MAX_SLOTS):
            if table[candidate * int_count + I_DATA] == address:
                slot = candidate
                break
        if slot < 0:  # an mjData this contact was not installed for: no snow forces
            return
        ci = carray(int_pointer(int_address + 8 * int_count * slot), int_count)
        cf = carray(float_pointer(float_address + 8 * float_count * slot), float_count)
        xpos = float_pointer(ci[I_XPOS])
        xaxis = float_pointer(ci[I_XAXIS])
        xanchor = float_pointer(ci[I_XANCHOR])
        qfrc = float_pointer(ci[I_QFRC])
        surface_n = ci[I_SURFACE_N]
        surface_x = carray(float_pointer(ci[I_SURFACE_X]), surface_n)
        surface_z = carray(float_pointer(ci[I_SURFACE_Z]), surface_n)
        max_sinkages = carray(float_pointer(ci[I_MAX_SINKAGE]), surface_n)
        kappas = carray(float_pointer(ci[I_KAPPA]), surface_n)
        log_terms = carray(float_pointer(ci[I_LOG_KAPPA_ZW]), surface_n)
        rut_n = ci[I_RUT_N]
        for wheel in range(ci[I_WHEELS]):
            base = I_WHEEL0 + wheel * WHEEL_STRIDE
            body = ci[base]
            x, y, z = xpos[3 * body], xpos[3 * body + 1], xpos[3 * body + 2]
            # np.interp on the sampled surface: same bracket, same formula.
            j = math.floor((x - surface_x[0]) / (surface_x[1] - surface_x[0]))
            j = min(max(j, 0), surface_n - 2)
            while j > 0 and x < surface_x[j]:
                j -= 1
            while j < surface_n - 2 and x >= surface_x[j + 1]:
                j += 1
            surface = interpolate(surface_x, surface_z, surface_n, x, j)
            max_sinkage = interpolate(surface_x, max_sinkages, surface_n, x, j)
            overlap = surface - (z - cf[F_RADIUS])
            rut = 0.0
            if rut_n > 0:
                nodes = carray(float_pointer(ci[I_RUT]), rut_n)
                position = (x - cf[F_RUT_START]) / cf[F_RUT_SPACING]
                index = math.floor(position)
                if 0 <= index < rut_n - 1:
                    fraction = position - index
                    rut = (1.0 - fraction) * nodes[index] + fraction * nodes[index + 1]
            sinkage = 0.0
            if max_sinkage != 0.0:
                depth = max_sinkage
                if overlap > 0.0:
                    kappa = interpolate(surface_x, kappas, surface_n, x, j)
                    log_term = interpolate(surface_x, log_terms, surface_n, x, j)
                    omega = wright_omega(kappa * (max_sinkage - overlap) + log_term, 0)
                    depth = min(omega / kappa, max_sinkage)
                sinkage = max_sinkage - depth
            sinkage = max(sinkage, rut)
            compression = overlap - sinkage
            if ci[I_UNILATERAL] != 0:
                compression = max(compression, 0.0)
            force = cf[F_TIRE_K] * compression
            for k in range(ci[base + 1]):
                dof, joint, kind = ci[base + 2 + 3 * k], ci[base + 3 + 3 * k], ci[base + 4 + 3 * k]
                ax, ay, az = xaxis[3 * joint], xaxis[3 * joint + 1], xaxis[3 * joint + 2]
                if kind == JOINT_SLIDE:
                    qfrc[dof] += force * az
                else:  # hinge: (a x (p - anchor))_z
                    rx = x - xanchor[3 * joint]
                    ry = y - xanchor[3 * joint + 1]
                    qfrc[dof] += force * (ax * ry - ay * rx)

    return passive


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


@contextlib.contextmanager
def native_callback(contact, mj_model: mujoco.MjModel, data: mujoco.MjData | Sequence[mujoco.MjData]) -> Iterator[None]:
    """Give each ``data`` a context slot filled from a ``WongContact``; make sure the callback is installed.

    Pass the per-thread datas of a ``mujoco.rollout`` to run it on several
    threads. Several simulations may hold slots at once; the process-wide
    ``mjcb_passive`` is installed with the first slot and removed with the
    last, also when an exception flies. The rut is shared and only read.
    """
    datas = [data] if isinstance(data, mujoco.MjData) else list(data)
    if len(contact.wheel_body_ids) > MAX_WHEELS:
        raise ValueError(f"at most {MAX_WHEELS} wheels")
    function = passive_cfunc()
    with _lock:
        free = [slot for slot in range(MAX_SLOTS) if slot not in _slots_in_use]
        if len(free) < len(datas):
            raise RuntimeError(f"more than {MAX_SLOTS} simultaneous compiled snow contacts")
        if not _slots_in_use and mujoco.get_mjcb_passive() is not None:
            raise RuntimeError("another mjcb_passive callback is installed; remove it first")
        slots = free[: len(datas)]
        for slot, one in zip(slots, datas, strict=True):
            _fill_slot(slot, contact, mj_model, one)  # may refuse the model: nothing is registered before it
        for slot, one in zip(slots, datas, strict=True):
            _slots_in_use[slot] = (contact.surface_x_m, contact.track, contact.rut, one)
            _CONTEXT_INT[slot, I_DATA] = one._address  # last: the slot is live from here
        if mujoco.get_mjcb_passive() is None:
            mujoco.set_mjcb_passive(function.ctypes)
    try:
        yield
    finally:
        with _lock:
            for slot in slots:
                _CONTEXT_INT[slot, I_DATA] = 0
                del _slots_in_use[slot]
            if not _slots_in_use:
                mujoco.set_mjcb_passive(None)


def _fill_slot(slot: int, contact, mj_model: mujoco.MjModel, data: mujoco.MjData) -> None:
    track = contact.track
    # The native code reads surface_n float64s from each address: make sure that is what is there.
    for values in (contact.surface_x_m, *(getattr(track, f.name) for f in dataclasses.fields(track))):
        if values.dtype != np.float64 or not values.flags.c_contiguous or values.size != contact.surface_x_m.size:
            raise ValueError("the sampled track must be contiguous float64 arrays of one length")
    ci, cf = _CONTEXT_INT[slot], _CONTEXT_FLOAT[slot]
    ci[:] = 0
    cf[:] = 0.0
    ci[I_WHEELS] = len(contact.wheel_body_ids)
    ci[I_XPOS], ci[I_XAXIS] = data.xpos.ctypes.data, data.xaxis.ctypes.data
    ci[I_XANCHOR], ci[I_QFRC] = data.xanchor.ctypes.data, data.qfrc_passive.ctypes.data
    ci[I_SURFACE_X], ci[I_SURFACE_Z] = contact.surface_x_m.ctypes.data, contact.virgin_surface_m.ctypes.data
    ci[I_SURFACE_N] = contact.surface_x_m.size
    if contact.rut is not None:
        ci[I_RUT], ci[I_RUT_N] = contact.rut.sinkage_nodes_m.ctypes.data, contact.rut.sinkage_nodes_m.size
        cf[F_RUT_START], cf[F_RUT_SPACING] = contact.rut.start_m, contact.rut.spacing_m
    ci[I_UNILATERAL] = int(contact.unilateral)
    ci[I_MAX_SINKAGE], ci[I_KAPPA] = track.max_sinkage_m.ctypes.data, track.kappa_per_m.ctypes.data
    ci[I_LOG_KAPPA_ZW] = track.log_kappa_max_sinkage.ctypes.data
    cf[F_TIRE_K], cf[F_RADIUS] = contact.tire_stiffness_n_per_m, contact.tire_radius_m
    for wheel, body_id in enumerate(contact.wheel_body_ids):
        base = I_WHEEL0 + wheel * WHEEL_STRIDE
        chain = _wheel_chain(mj_model, int(body_id))
        ci[base], ci[base + 1] = body_id, len(chain)
        for k, entry in enumerate(chain):
            ci[base + 2 + 3 * k : base + 5 + 3 * k] = entry
