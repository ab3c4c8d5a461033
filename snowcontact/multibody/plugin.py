"""The snow contact's MuJoCo engine plugin ``snowcontact.wong`` (``snowcontact/plugin/wong.c``): load it, bind it.

The package's build compiles the plugin against the installed MuJoCo's headers; ``load_plugin`` registers it
with MuJoCo once per process (``mujoco.mj_loadPluginLibrary``), after checking that it was built for the MuJoCo
this process runs. An instance whose MJCF ``<config>`` names its wheels binds itself (``scene_config`` writes
the keys; ``plugin/config.c`` reads them), for scenes any MuJoCo program steps. snowcontact's own runs declare
unconfigured instances, one per wheel track (``mjcf.scene_xml``): such an instance does nothing until
``bound_contacts`` binds it to a ``WongContact``: its
``SwBinding`` (the C struct, mirrored here field for field) then points into the contact's arrays, the sampled
track, the tyre and the ruts, which the Python side owns and moves on in place. The values that change step
by step (each wheel's outputs, the traction command, the last state's positions and sinkages, the speed
controller's integral) are the instance's plugin state, which ``mj_resetData``, ``mj_copyData`` and
``mujoco.rollout`` carry.

Per step MuJoCo calls the instance's ``compute`` (at each RK4 stage: the forces; the radial tyre's linearised about
the step's start, ``WongContact.stage_forces``) and, after integration, its ``advance``: the evaluation at the
new state (in full: the outputs, the next step's base and the rut presses over the step; or, where a base serves
two steps, linearised about it, nothing pressed: ``WongContact.step_end_forces``), the speed controller's next
command; the order of ``stepping._python_steps``, the Python reference.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import math
import os
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from snowcontact.drive import SpeedController
from snowcontact.multibody.track import SURFACE_SPACING_M
from snowcontact.params import (
    BARE_GROUND_FRICTION,
    BELLY_MAX_PRESSURE_PER_STRENGTH,
    ROLLING_RESISTANCE_COEFFICIENT,
    SNOW_COHESION_PA,
    SNOW_FRICTION_ANGLE_DEG,
    TRAILING_DEPTH_SCALE_M,
    snow_strength_pa,
)
from snowcontact.snow import BULLDOZING_COHESIVE_PA, BULLDOZING_WEIGHT_PER_M
from snowcontact.tire import MIN_RAY_INCIDENCE, RAY_ONSET_COMPRESSION_M

if TYPE_CHECKING:
    import mujoco

PLUGIN_NAME = "snowcontact.wong"
MAX_WHEELS = 4
"""Wheels per track an instance takes."""
MAX_CHAIN = 8
"""Joints from the world to a wheel: a driven half-car has travel, heave, pitch, longitudinal, suspension, spin."""
MAX_STRIPS = 128
"""A snow field's strips under one track an instance takes (the C ``SW_MAX_STRIPS``)."""
SCRATCH_PER_RAY = 7
"""The radial tyre's working room per ray in the plugin (the C ``SW_SCRATCH_PER_RAY``): its forces, loaded area
and Jacobian terms, summed once the fan is through."""
SURFACE_BLOCK = 16
"""Samples of the surface whose highest point bounds a radial tyre's ray: a ray whose tip clears it does not
touch, and is not evaluated."""
OUTPUT_NAMES = (
    "fx_n",
    "fz_n",
    "normal_force_n",
    "sinkage_m",
    "motion_resistance_n",
    "traction_n",
    "belly_load_n",
    "belly_drag_n",
)
"""What the plugin records per wheel (``WheelForces`` attributes), in this order."""
STATE_OUTPUT, STATE_COMMAND = 0, len(OUTPUT_NAMES) * MAX_WHEELS
STATE_PREVIOUS_X = STATE_COMMAND + MAX_WHEELS
STATE_PREVIOUS_SINKAGE = STATE_PREVIOUS_X + MAX_WHEELS
STATE_HAS_PREVIOUS = STATE_PREVIOUS_SINKAGE + MAX_WHEELS
STATE_INTEGRAL = STATE_HAS_PREVIOUS + 1
STATE_HAS_BASE = STATE_INTEGRAL + 1
STATE_BASE_USES = STATE_HAS_BASE + 1
BASE_VALUES = 11
"""What the radial tyre's stages linearise about, per wheel (the C enum ``SW_BASE_*``)."""
STATE_PREVIOUS_Z = STATE_BASE_USES + 1 + BASE_VALUES * MAX_WHEELS
STATE_PREVIOUS_TIME = STATE_PREVIOUS_Z + MAX_WHEELS
STATE_KEPT_RUT = STATE_PREVIOUS_TIME + 1
STATE_DRIVE_AT_LIMIT = STATE_KEPT_RUT + MAX_WHEELS
STATE_BASE_SPAN = STATE_DRIVE_AT_LIMIT + 1
STATE_SPAN_FITS = STATE_BASE_SPAN + 1
STATE_SIZE = STATE_SPAN_FITS + 1
"""The instance's plugin state (the C enum ``SW_STATE_*``)."""

_double_p = ctypes.POINTER(ctypes.c_double)
_wheels_ints = ctypes.c_int64 * MAX_WHEELS
_chain_ints = (ctypes.c_int64 * MAX_CHAIN) * MAX_WHEELS


class SwBinding(ctypes.Structure):
    """The C ``SwBinding``: what an instance reads (see ``wong.c``). Every field is 8 bytes: no padding."""

    _fields_ = [
        ("bound", ctypes.c_int64),
        ("commits", ctypes.c_int64),
        ("wheels", ctypes.c_int64),
        ("wheel_body", _wheels_ints),
        ("chain_length", _wheels_ints),
        ("chain_dof", _chain_ints),
        ("chain_joint", _chain_ints),
        ("chain_type", _chain_ints),
        ("samples", ctypes.c_int64),
        *((name, _double_p) for name in ("surface_x", "surface_z", "surface_slope", "strength", "max_sinkage")),
        *((name, _double_p) for name in ("kappa", "log_kappa_max_sinkage", "snow_top", "block_top")),
        *((name, ctypes.c_int64) for name in ("radial", "normal_force", "torque_drive", "unilateral", "rays")),
        *((name, _double_p) for name in ("ray_sin", "ray_cos", "ray_stiffness", "ray_area")),
        *((name, ctypes.c_double) for name in ("tire_stiffness", "radius", "contact_area", "tire_width")),
        *((name, ctypes.c_double) for name in ("min_incidence", "rolling_coefficient", "cohesion_pa")),
        ("tan_friction", ctypes.c_double),
        ("bare_friction", ctypes.c_double),
        ("belly_body", ctypes.c_int64),
        ("belly_offset", ctypes.c_double * 3),
        ("belly_width", ctypes.c_double),
        ("rut_nodes", ctypes.c_int64),
        ("rut_first", ctypes.c_int64),
        ("rut_start", ctypes.c_double),
        ("rut_spacing", ctypes.c_double),
        ("rut", _double_p),
        ("met_rut", _double_p * MAX_WHEELS),
        ("field_strips", ctypes.c_int64),
        ("field_rows", _double_p),
        ("field_caps", _double_p),
        ("scratch", _double_p),
        ("output", _double_p),
        ("travel_dof", ctypes.c_int64),
        ("all_wheels", ctypes.c_int64),
        *((name, ctypes.c_double) for name in ("target_mps", "proportional", "integral_gain", "force_limit_n")),
        ("linear_stages", ctypes.c_int64),
        ("square_root_rays", ctypes.c_int64),
        ("ray_onset_compression", ctypes.c_double),
        ("belly_area", ctypes.c_double),
        ("belly_max_pressure_per_strength", ctypes.c_double),
        ("trailing_coefficient", ctypes.c_double * MAX_WHEELS),
        ("trailing_depth_scale", ctypes.c_double),
        ("final_strength", ctypes.c_double),
        ("bulldozing_cohesive_pa", ctypes.c_double),
        ("bulldozing_weight_per_m", ctypes.c_double),
        ("full_outputs", ctypes.c_int64),
        ("rays_first", _wheels_ints),
        ("rays_end", _wheels_ints),
    ]


class PluginError(RuntimeError):
    """The plugin is missing or was built for another MuJoCo: one line saying what to do."""


def plugin_path() -> str:
    """The built plugin library, for ``mujoco.mj_loadPluginLibrary`` in any MuJoCo program."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    found = sorted(glob.glob(os.path.join(here, "libsnowcontact_wong*.so")))
    if not found:
        raise PluginError(
            f"the snow contact plugin is not built in {here}: reinstall snowcontact (pip install -e .), "
            "which needs a C compiler (gcc or clang)"
        )
    return found[0]


def load_plugin() -> ctypes.CDLL:
    """Register the plugin with MuJoCo (once per process); its library, for the tests' entry points.

    Also snowcontact's ``mujoco.plugins`` entry point, which ``import mujoco`` runs: this module imports MuJoCo
    only here and where a run needs it, so that importing it first (``snowcontact.plugin_path()``) leaves it
    whole for the entry point."""
    import mujoco  # the first import runs the entry point, which registers the plugin: _registered is kept

    return _registered(mujoco)


@functools.lru_cache(maxsize=1)
def _registered(mujoco) -> ctypes.CDLL:
    path = plugin_path()
    try:
        library = ctypes.CDLL(path)
    except OSError as error:
        raise PluginError(
            f"the snow contact plugin does not load with MuJoCo {mujoco.__version__} ({error}): reinstall snowcontact"
        ) from None
    check_build(
        library.snowcontact_wong_header_version(),
        mujoco.mj_version(),
        library.snowcontact_wong_binding_size(),
        library.snowcontact_wong_state_size(),
    )
    mujoco.mj_loadPluginLibrary(path)
    library.snowcontact_wong_config_key.restype = ctypes.c_char_p
    library.snowcontact_wong_config_key.argtypes = [ctypes.c_int]
    library.snowcontact_wong_wright_omega.restype = ctypes.c_double
    library.snowcontact_wong_wright_omega.argtypes = [ctypes.c_double]
    library.snowcontact_wong_sum_within.restype = ctypes.c_double
    library.snowcontact_wong_sum_within.argtypes = [_double_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64]
    return library


def check_build(built_version: int, running_version: int, binding_bytes: int, state_size: int) -> None:
    """Refuse, in one line, a plugin built for another MuJoCo or another ``SwBinding`` than this module's."""
    if built_version != running_version:
        raise PluginError(
            f"the snow contact plugin was built for MuJoCo {built_version} but MuJoCo {running_version} runs: "
            "reinstall snowcontact (pip install -e .)"
        )
    if binding_bytes != ctypes.sizeof(SwBinding) or state_size != STATE_SIZE:
        raise PluginError(
            "the snow contact plugin and snowcontact disagree on its binding or state: reinstall snowcontact"
        )


def _pointer(values: np.ndarray, name: str, size: int):
    """A pointer to ``values``, which the plugin reads as ``size`` contiguous float64s."""
    if values.dtype != np.float64 or not values.flags.c_contiguous or values.size != size:
        raise ValueError(f"{name} must be a contiguous float64 array of {size} values")
    return values.ctypes.data_as(_double_p)


def _wheel_chain(mj_model: mujoco.MjModel, body_id: int) -> list[tuple[int, int, int]]:
    """(dof, joint, type) of every slide or hinge joint from the world to this body."""
    import mujoco

    supported = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
    chain = []
    while body_id > 0:
        start, count = mj_model.body_jntadr[body_id], mj_model.body_jntnum[body_id]
        for joint in range(start, start + count):
            kind = int(mj_model.jnt_type[joint])
            if kind not in supported:
                raise ValueError(f"the snow contact plugin supports slide and hinge joints only, not joint {joint}")
            chain.append((int(mj_model.jnt_dofadr[joint]), joint, kind))
        body_id = mj_model.body_parentid[body_id]
    if len(chain) > MAX_CHAIN:
        raise ValueError(f"wheel chain of {len(chain)} joints exceeds {MAX_CHAIN}")
    return chain[::-1]


def block_tops(surface_m: np.ndarray) -> np.ndarray:
    """The highest surface of each block of ``SURFACE_BLOCK`` samples."""
    return np.maximum.reduceat(surface_m, np.arange(0, surface_m.size, SURFACE_BLOCK))


class BoundContact:
    """One ``WongContact`` bound to its plugin instance in one ``mjData``.

    Attributes:
        state: the instance's plugin state, a view of ``data.plugin_state`` (``STATE_*``).
        outputs: the plugin state's outputs, (len(OUTPUT_NAMES), wheels), a view.
        output: the buffer each evaluation writes: the outputs, then for the radial tyre each wheel's column x
            and column sinkage (NaN: not loaded), written for every ray by ``record`` (a full evaluation
            elsewhere leaves the rays clear at either end of the fan as they were).
    """

    def __init__(
        self, contact, mj_model: mujoco.MjModel, data: mujoco.MjData, instance: int, commits: bool, controller
    ) -> None:
        window, ruts, tire, setup = contact.window, contact.ruts, contact.tire, contact.setup
        wheels, samples = len(contact.wheel_body_ids), window.surface_x_m.size
        if wheels > MAX_WHEELS:
            raise ValueError(f"the snow contact plugin takes at most {MAX_WHEELS} wheels per track, not {wheels}")
        self.contact, self.instance, self.wheels, self.rays = contact, instance, wheels, tire.ray_count
        self.radial = setup.tire_model == "radial"
        binding = SwBinding()
        binding.wheels = wheels
        for wheel, body_id in enumerate(contact.wheel_body_ids):
            chain = _wheel_chain(mj_model, int(body_id))
            binding.wheel_body[wheel], binding.chain_length[wheel] = int(body_id), len(chain)
            for k, (dof, joint, kind) in enumerate(chain):
                binding.chain_dof[wheel][k], binding.chain_joint[wheel][k], binding.chain_type[wheel][k] = (
                    dof,
                    joint,
                    kind,
                )
        self.block_top = block_tops(window.virgin_surface_m)
        # The same numpy calls as evaluate's: the same values, bit for bit.
        self.ray_sin, self.ray_cos = np.sin(tire.angle_rad), np.cos(tire.angle_rad)
        self.scratch = np.zeros(SCRATCH_PER_RAY * tire.ray_count)  # this data's own: one thread at a time
        self.output = np.zeros(len(OUTPUT_NAMES) * wheels + 2 * wheels * tire.ray_count)
        track = window.track
        binding.samples = samples
        for name, values in (
            ("surface_x", window.surface_x_m),
            ("surface_z", window.virgin_surface_m),
            ("surface_slope", window.surface_slope),
            ("strength", window.strength_pa),
            ("max_sinkage", track.max_sinkage_m),
            ("kappa", track.kappa_per_m),
            ("log_kappa_max_sinkage", track.log_kappa_max_sinkage),
            ("snow_top", window.snow_top_m),
        ):
            setattr(binding, name, _pointer(values, f"the track's {name}", samples))
        binding.block_top = _pointer(self.block_top, "the block tops", self.block_top.size)
        binding.radial, binding.rays = int(self.radial), tire.ray_count
        binding.normal_force, binding.torque_drive = int(setup.contact_force == "normal"), int(setup.drive == "torque")
        binding.unilateral = int(contact.unilateral)
        binding.ray_sin = _pointer(self.ray_sin, "the rays' sines", tire.ray_count)
        binding.ray_cos = _pointer(self.ray_cos, "the rays' cosines", tire.ray_count)
        binding.ray_stiffness = _pointer(tire.stiffness_n_per_m, "the rays' stiffness", tire.ray_count)
        binding.ray_area = _pointer(tire.column_area_m2, "the rays' column area", tire.ray_count)
        binding.tire_stiffness, binding.radius = contact.tire_stiffness_n_per_m, tire.radius_m
        binding.contact_area, binding.tire_width = contact.contact_area_m2, contact.tire_width_m
        binding.min_incidence, binding.rolling_coefficient = MIN_RAY_INCIDENCE, ROLLING_RESISTANCE_COEFFICIENT
        binding.cohesion_pa, binding.bare_friction = SNOW_COHESION_PA, BARE_GROUND_FRICTION
        binding.tan_friction = math.tan(math.radians(SNOW_FRICTION_ANGLE_DEG))  # tire.traction_limit_n's expression
        binding.bulldozing_cohesive_pa = BULLDOZING_COHESIVE_PA
        binding.bulldozing_weight_per_m = BULLDOZING_WEIGHT_PER_M
        binding.belly_body = -1
        if contact.belly_body_id is not None:  # the belly drags in driven runs only
            binding.belly_body = contact.belly_body_id
            binding.belly_offset[:] = [float(v) for v in contact.belly_offset_m]
            binding.belly_width = contact.belly_width_m
            binding.belly_area = contact.belly_area_m2
            binding.belly_max_pressure_per_strength = BELLY_MAX_PRESSURE_PER_STRENGTH
        if ruts.rut is not None:
            self._bind_ruts(binding, ruts, wheels)
            binding.trailing_coefficient[:wheels] = [float(c) for c in contact.trailing_coefficient]
            binding.trailing_depth_scale = TRAILING_DEPTH_SCALE_M
            binding.final_strength = snow_strength_pa(contact.scenario.snow_law.final_density_gcc)
        binding.scratch = self.scratch.ctypes.data_as(_double_p)
        binding.output = self.output.ctypes.data_as(_double_p)
        if controller is not None:
            binding.travel_dof = int(mj_model.joint("travel").dofadr[0])
            binding.all_wheels, binding.force_limit_n = controller.wheel_count, controller.wheel_force_limit_n
            binding.target_mps, binding.proportional = controller.target_mps, controller.proportional_n_per_mps
            binding.integral_gain = controller.integral_n_per_m
        binding.commits = int(commits)
        binding.linear_stages = int(contact.linear_stages)
        binding.square_root_rays = int(tire.law == "square-root")
        binding.ray_onset_compression = RAY_ONSET_COMPRESSION_M
        self.state = data.plugin_state[mj_model.plugin_stateadr[instance] :][:STATE_SIZE]
        self.outputs = self.state[STATE_OUTPUT:STATE_COMMAND].reshape(len(OUTPUT_NAMES), MAX_WHEELS)[:, :wheels]
        self.state[:] = 0.0
        self.state[STATE_COMMAND : STATE_COMMAND + wheels] = contact.traction_command_n
        binding.bound = 1
        self._live = SwBinding.from_address(int(data.plugin_data[instance]))
        ctypes.memmove(ctypes.addressof(self._live), ctypes.addressof(binding), ctypes.sizeof(SwBinding))

    def _bind_ruts(self, binding: SwBinding, ruts, wheels: int) -> None:
        rut = ruts.rut
        count = rut.sinkage_nodes_m.size
        binding.rut_nodes, binding.rut_first = count, rut.first_node
        binding.rut_start, binding.rut_spacing = rut.start_m, rut.spacing_m
        binding.rut = _pointer(rut.sinkage_nodes_m, "the rut's nodes", count)
        if len(ruts.met_ruts) != wheels:
            raise ValueError("one met rut per wheel")
        layout = (rut.start_m, rut.spacing_m, rut.first_node)
        for wheel, met in enumerate(ruts.met_ruts):
            if (met.start_m, met.spacing_m, met.first_node) != layout:
                raise ValueError("the met ruts must lie on the rut's nodes")
            binding.met_rut[wheel] = _pointer(met.sinkage_nodes_m, "a met rut's nodes", count)
        strips = ruts.field_strips
        if any((strip.start_m, strip.spacing_m, strip.first_node) != layout for strip in strips):
            raise ValueError("the snow field's strips must lie on the rut's nodes")
        addresses = [_pointer(strip.sinkage_nodes_m, "a strip's nodes", count) for strip in strips]
        # The strips under a track are consecutive rows of the field's grid: the plugin reads them as one.
        starts = [ctypes.cast(address, ctypes.c_void_p).value for address in addresses]
        if starts and starts != [starts[0] + 8 * count * i for i in range(len(starts))]:
            raise ValueError("the snow field's strips under a track must be consecutive rows of its grid")
        if self.radial and self.contact.tire.law == "square-root" and len(strips) > MAX_STRIPS:
            raise ValueError(
                f"the snow contact plugin takes at most {MAX_STRIPS} field strips per track, not {len(strips)}"
            )
        binding.field_strips = len(strips)
        if strips:
            binding.field_rows = addresses[0]
            binding.field_caps = _pointer(ruts.field_caps_m, "the strips' z_w", len(strips) * count)

    def record(self, mj_model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, ...]:
        """The contact's outputs at the data's state (``mj_forward``): (fx, fz, normal force, sinkage, motion
        resistance, traction), each (wheels,), then for the radial tyre column x and column sinkage,
        (wheels, rays): a full evaluation, not one linearised about an earlier state."""
        import mujoco

        self.state[STATE_HAS_BASE] = 0.0
        self._live.full_outputs = 1
        try:
            mujoco.mj_forward(mj_model, data)
        finally:
            self._live.full_outputs = 0
        rows = len(OUTPUT_NAMES) * self.wheels
        values = tuple(self.output[:rows].reshape(len(OUTPUT_NAMES), self.wheels).copy())
        if not self.radial:
            return values
        columns = self.output[rows:].reshape(2, self.wheels, self.rays).copy()
        return (*values, columns[0], columns[1])

    def start(self, data: mujoco.MjData) -> None:
        """Take the outputs of the last evaluation (an ``mj_forward`` at the start) as the first row's: the
        state the first step's presses begin from."""
        wheels = self.wheels
        self.outputs[:] = self.output[: len(OUTPUT_NAMES) * wheels].reshape(len(OUTPUT_NAMES), wheels)
        self.state[STATE_PREVIOUS_X : STATE_PREVIOUS_X + wheels] = self.contact.wheel_positions(data)[0]
        sinkage = self.outputs[OUTPUT_NAMES.index("sinkage_m")]
        self.state[STATE_PREVIOUS_SINKAGE : STATE_PREVIOUS_SINKAGE + wheels] = sinkage
        self.state[STATE_HAS_PREVIOUS] = 1.0
        self.state[STATE_BASE_USES] = 0.0  # the first step's stages linearise about the start, as the loop's
        self.state[STATE_SPAN_FITS] = 0.0  # no span ended yet: the first base serves one step
        self.state[STATE_KEPT_RUT : STATE_KEPT_RUT + MAX_WHEELS] = np.nan  # advance's own forces alone are taken again

    def refresh(self) -> None:
        """After ``WongContact.follow``: the window's arrays changed in place, the ruts hold other nodes."""
        self.block_top[:] = block_tops(self.contact.window.virgin_surface_m)
        self.state[STATE_KEPT_RUT : STATE_KEPT_RUT + MAX_WHEELS] = np.nan  # forces found in the old window
        if self.contact.ruts.rut is not None:
            self._live.rut_first = self.contact.ruts.rut.first_node

    def unbind(self) -> None:
        self._live.bound = 0


@contextlib.contextmanager
def bound_contacts(
    contacts: Sequence,
    mj_model: mujoco.MjModel,
    data: mujoco.MjData,
    commits: bool = True,
    controller: SpeedController | None = None,
) -> Iterator[list[BoundContact]]:
    """Bind each wheel track's contact to the data's plugin instance of that track, in order; unbind at the end,
    also when an exception flies. With ``commits`` each step's ``advance`` records the outputs, presses the ruts
    and, with a ``controller`` (its constants; the plugin keeps the integral), runs the speed controller;
    without, the plugin only reads the ruts (several datas may then share them, as the threads of a
    ``mujoco.rollout``)."""
    load_plugin()
    if mj_model.nplugin < len(contacts):
        raise ValueError(f"the model has {mj_model.nplugin} snow contact instances for {len(contacts)} wheel tracks")
    bound: list[BoundContact] = []
    try:
        for instance, contact in enumerate(contacts):
            bound.append(BoundContact(contact, mj_model, data, instance, commits, controller))
        yield bound
    finally:
        for one in bound:
            one.unbind()


def instance_config(mj_model: mujoco.MjModel, instance: int) -> dict[str, str]:
    """The ``<config>`` keys an instance of the plugin was given (those not given are left out)."""
    library = load_plugin()
    start = int(mj_model.plugin_attradr[instance])
    end = int(mj_model.plugin_attradr[instance + 1]) if instance + 1 < mj_model.nplugin else mj_model.plugin_attr.size
    values = bytes(mj_model.plugin_attr[start:end]).split(b"\0")
    config = {}
    for index, value in enumerate(values):
        key = library.snowcontact_wong_config_key(index)
        if key is None:
            break
        if value:
            config[key.decode()] = value.decode()
    return config


def _number(value: float) -> str:
    """A float as a scene writes it: 12 significant digits, so that a scene reads the same on every machine
    (the last digits of a root found by brentq differ between builds of libm)."""
    return f"{float(value) + 0.0:.12g}"


def scene_config(contact, mj_model: mujoco.MjModel, controller: SpeedController | None = None) -> dict[str, str]:
    """The ``<config>`` keys with which an instance of the plugin binds itself to this contact's track in a scene
    (``wong.h``, ``config.c``): the same tyre, snow, ruts and drive as ``BoundContact``'s binding, the ground left to
    the scene's own geoms, the snow at the contact's uniform depth."""
    from snowcontact.params import SNOW_STRENGTH_PA_PER_GCC
    from snowcontact.tire import RAY_HALF_ANGLE_RAD

    scenario, setup, tire, window = contact.scenario, contact.setup, contact.tire, contact.window
    snow = scenario.snow
    if scenario.snow_surface != "uniform" or not np.all(window.track.max_sinkage_m == window.track.max_sinkage_m[0]):
        raise ValueError("a scene's snow contact takes uniform snow only")
    names = [mj_model.body(int(body)).name for body in contact.wheel_body_ids]
    carrier = mj_model.body_parentid[int(contact.wheel_body_ids[0])]
    end_m = window.start_m + (window.total_samples - 1) * SURFACE_SPACING_M
    radial = setup.tire_model == "radial"
    config = {
        "wheels": " ".join(names),
        "tire": "radial" if radial else "point",
        "contact_force": setup.contact_force,
        "unilateral": "true" if contact.unilateral else "false",
        "tire_radius_m": _number(tire.radius_m),
        "tire_stiffness_n_per_m": _number(contact.tire_stiffness_n_per_m),
        "contact_area_m2": _number(contact.contact_area_m2),
        "tire_width_m": _number(contact.tire_width_m),
        "snow_depth_m": _number(snow.depth_m),
        "snow_density_gcc": _number(snow.density_gcc),
        "final_density_gcc": _number(scenario.snow_law.final_density_gcc),
        "strength_pa_per_gcc": _number(SNOW_STRENGTH_PA_PER_GCC),
        "snow_memory": snow.memory,
        "track_start_m": _number(window.start_m),
        "track_end_m": _number(end_m),
        "track_y_m": _number(mj_model.body_pos[carrier][1]),
        "sample_spacing_m": _number(SURFACE_SPACING_M),
        "rolling_resistance": _number(ROLLING_RESISTANCE_COEFFICIENT),
        "snow_cohesion_pa": _number(SNOW_COHESION_PA),
        "snow_friction_deg": _number(SNOW_FRICTION_ANGLE_DEG),
        "bare_friction": _number(BARE_GROUND_FRICTION),
        "min_ray_incidence": _number(MIN_RAY_INCIDENCE),
        "bulldozing_cohesive_pa": _number(BULLDOZING_COHESIVE_PA),
        "bulldozing_weight_per_m": _number(BULLDOZING_WEIGHT_PER_M),
        "drive": setup.drive,
    }
    if radial:
        config["ray_count"] = str(tire.ray_count)
        config["ray_half_angle_deg"] = _number(math.degrees(RAY_HALF_ANGLE_RAD))
        config["ray_stiffness_n_per_m"] = _number(tire.stiffness_n_per_m[0])
        config["ray_law"] = tire.law
        if tire.law == "square-root":
            config["ray_onset_compression_m"] = _number(RAY_ONSET_COMPRESSION_M)
    rut = contact.ruts.rut
    if rut is not None:
        config["rut_spacing_m"] = _number(rut.spacing_m)
        config["run_in_sinkage_m"] = _number(rut.sinkage_nodes_m[1])  # _press_run_in's static rut behind x = 0
        config["trailing_coefficients"] = " ".join(_number(c) for c in contact.trailing_coefficient)
        config["trailing_depth_scale_m"] = _number(TRAILING_DEPTH_SCALE_M)
    if setup.drive == "torque":
        if controller is None:
            raise ValueError("a torque-driven scene needs its speed controller")
        config.update(
            travel_joint="travel",
            target_speed_mps=_number(controller.target_mps),
            proportional_n_per_mps=_number(controller.proportional_n_per_mps),
            integral_n_per_m=_number(controller.integral_n_per_m),
            wheel_force_limit_n=_number(controller.wheel_force_limit_n),
            holding_force_n=_number(controller.integral_m * controller.integral_n_per_m),
        )
        if contact.belly_body_id is not None:
            config.update(
                belly_body=mj_model.body(contact.belly_body_id).name,
                belly_offset_m=" ".join(_number(v) for v in contact.belly_offset_m),
                belly_width_m=_number(contact.belly_width_m),
                belly_area_m2=_number(contact.belly_area_m2),
                belly_max_pressure_per_strength=_number(BELLY_MAX_PRESSURE_PER_STRENGTH),
            )
    return config
