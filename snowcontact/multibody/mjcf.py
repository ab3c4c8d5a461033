"""MJCF generation: the MuJoCo models under ``models/`` come from the presets.

The vehicle XMLs, scene XMLs and bump meshes are written by
``snowcontact generate-models`` from ``snowcontact.params`` and the table-1 bumps,
so the numbers have one home; a test fails when the committed files differ from
a fresh generation. Runs build the same XML in memory for their own vehicle and
scenario (``vehicle_xml``, ``scene_xml``).

Layout (MuJoCo Menagerie): ``models/hmmwv_quarter``, ``models/hmmwv_half`` and
``models/hmmwv_full``, each with the vehicle XML (with a ``home`` keyframe), ``scene.xml`` and
``scene_*.xml`` that include it, ``assets/`` meshes, ``README.md`` and ``LICENSE``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np
import trimesh

from snowcontact.params import (
    CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2,
    CHRONO_HMMWV_CHASSIS_MASS_KG,
    LONGITUDINAL_DAMPING_RATIO,
    LONGITUDINAL_STIFFNESS_N_PER_M,
    STANDARD_GRAVITY_MPS2,
    VEHICLES,
    FullCar,
    HalfCar,
    VehicleCorner,
)
from snowcontact.scenario import DEFAULT_DT_S
from snowcontact.terrain import OBSTACLES, CircularBump, bump_mesh

SOURCE_TREE = Path(__file__).resolve().parents[2]
MODELS_DIR = SOURCE_TREE / "models"
"""The committed models of a source checkout (an installed package has none: pass a folder)."""


def in_source_tree() -> bool:
    """Whether this snowcontact runs from its source checkout (an editable install), which holds ``models/``."""
    return (SOURCE_TREE / "pyproject.toml").is_file() and MODELS_DIR.is_dir()


TRAVEL_ARMATURE_KG = 1e9
"""Armature on the forward slide: keeps the speed constant (model-notes section 10)."""
CARRIER_MASS_FRACTION = 0.3
"""Share of the unsprung mass in the suspension carrier; the rest is the wheel (assumption)."""
NATIVE_TIRE_IMPEDANCE = 0.001
"""Impedance d of the native tyre contact, the same at every penetration (solimp d0 = d_width).

MuJoCo's soft contact pushes along the normal with f = (a_ref - a_c) / R, a_c the wheel's acceleration along
the normal, a_ref the solref spring's reference acceleration and R = (1 - d) / d A_hat (A_hat: the wheel's
inverse mass, as the compiler estimates it). Besides the spring a_ref / R the force so carries an added mass
1 / R on the wheel. A low d keeps it small: 1 / R = 0.2 kg on the quarter-car's 65 kg wheel
(A_hat = 1 / (3 m_u)), its wheel-hop frequency 0.15 % low. MuJoCo clamps d to >= 1e-4.
"""
NATIVE_TIRE_SOLIMP = f"{NATIVE_TIRE_IMPEDANCE:g} {NATIVE_TIRE_IMPEDANCE:g} 0.001 0.5 2"
"""d0 = d_width: constant impedance, so the contact force is a linear spring in penetration."""
NATIVE_TIRE_DAMPING_RATIO = 0.0
"""Tyre damping of native contact, of the critical sqrt(k_u m_u): none, as the report's tyre spring."""
NATIVE_SOLVER_TOLERANCE = 1e-15
"""The constraint solver's tolerance (MuJoCo's default 1e-8), in the models' ``option``.

MuJoCo scales its convergence tests by the inverse trace of the inertia matrix, which the travel slide's
armature (``TRAVEL_ARMATURE_KG``, 1e9 kg) dominates: at 1e-8 the solver keeps the previous step's
acceleration (zero iterations) while it is close enough, up to 0.15 m/s^2 off on a wheel kicked at 5 cm/s,
and a wheel kicked at 1 cm/s rings 10 % fast. 1e-15 over the armature is about 1e-8 over the vehicle's own
inertia (~100 kg): one Newton iteration a step, 15 % more step time with native contact. Only native contact
makes constraints (``wong`` runs disable contact), so nothing else meets the solver.
"""
CHASSIS_HALF_SIZE_M = {"quarter": (0.5, 0.3, 0.15), "half": (2.35, 0.3, 0.2), "full": (2.35, 0.45, 0.12)}
"""Visual body box, m (no physics); the full car's is its frame, the cab has its own."""
SNOW_VISUAL_DEPTH_M = 0.145
"""Depth of the snow slab drawn in ``scene_snow.xml`` (the report's test depth)."""
HOME_QACC_TOLERANCE = 1e-8
"""Largest |qacc| (m/s^2, rad/s^2) left at the ``home`` keyframe by ``home_keyframe_qpos``."""
MODEL_LICENSE = """MIT License

Copyright (c) 2026 the snowcontact authors

Permission is hereby granted, free of charge, to any person obtaining a copy
of this software and associated documentation files (the "Software"), to deal
in the Software without restriction, including without limitation the rights
to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in all
copies or substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
SOFTWARE.
"""
"""The ``LICENSE`` of every model folder (the files are generated data, so a short permissive licence)."""


def mesh_bytes(mesh: trimesh.Trimesh) -> bytes:
    buffer = io.BytesIO()
    mesh.export(buffer, file_type="stl")
    return buffer.getvalue()


def _f(value: float) -> str:
    return f"{value:.10g}"


@dataclass(frozen=True)
class WheelSpec:
    """One wheel of a generated model: its name prefix and (x, y) offset from the body origin, m."""

    prefix: str
    x_m: float
    corner: VehicleCorner
    y_m: float = 0.0


def _wheel_xml(wheel: WheelSpec, native_solref: str, indent: str, driven: bool = False) -> str:
    corner, p = wheel.corner, wheel.prefix
    spring_ref = -corner.sprung_mass_kg * STANDARD_GRAVITY_MPS2 / corner.spring_stiffness_n_per_m
    carrier_kg = CARRIER_MASS_FRACTION * corner.unsprung_mass_kg
    wheel_kg = corner.unsprung_mass_kg - carrier_kg
    r, half_width = corner.tire_radius_m, corner.tire_width_m / 2
    spin_inertia = wheel_kg * r**2 / 2
    side_inertia = wheel_kg * (3 * r**2 + corner.tire_width_m**2) / 12
    lines = [f'<body name="{p}carrier" pos="{_f(wheel.x_m)} {_f(wheel.y_m)} {_f(-corner.ride_height_m)}">']
    if driven:
        # Fore-aft compliance of the carrier on its bushings: only a driven vehicle is pushed along the track.
        damping = 2 * LONGITUDINAL_DAMPING_RATIO * math.sqrt(LONGITUDINAL_STIFFNESS_N_PER_M * corner.unsprung_mass_kg)
        lines.append(
            f'  <joint name="{p}longitudinal" type="slide" axis="1 0 0"'
            f' stiffness="{_f(LONGITUDINAL_STIFFNESS_N_PER_M)}" damping="{_f(damping)}"/>'
        )
    lines += [
        f'  <joint name="{p}suspension" type="slide" axis="0 0 1" stiffness="{_f(corner.spring_stiffness_n_per_m)}"'
        f' springref="{_f(spring_ref)}" damping="{_f(corner.damping_n_s_per_m)}"/>',
        f'  <inertial pos="0 0 0" mass="{_f(carrier_kg)}" diaginertia="1 1 1"/>',
        f'  <geom name="{p}strut" class="visual" type="capsule" fromto="0 0 0 0 0 {_f(corner.ride_height_m * 0.8)}"'
        ' size="0.04" rgba="0.5 0.5 0.5 1"/>',
        f'  <body name="{p}wheel">',
        f'    <joint name="{p}spin" type="hinge" axis="0 1 0"/>',
        f'    <inertial pos="0 0 0" mass="{_f(wheel_kg)}"'
        f' diaginertia="{_f(side_inertia)} {_f(spin_inertia)} {_f(side_inertia)}"/>',
        f'    <geom name="{p}tire" class="visual" type="cylinder" size="{_f(r)} {_f(half_width)}"'
        ' quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.1 0.1 0.1 1"/>',
        f'    <geom name="{p}hub" class="visual" type="box" size="{_f(r * 0.7)} {_f(half_width * 1.05)} 0.05"'
        ' rgba="0.8 0.7 0.2 1"/>',
        f'    <geom name="{p}tire_collider" class="tire" type="sphere" size="{_f(r)}" solref="{native_solref}"/>',
        "  </body>",
        "</body>",
    ]
    return "\n".join(indent + line for line in lines)


def vehicle_xml(
    name: str,
    wheels: list[WheelSpec],
    sprung_mass_kg: float,
    pitch_inertia_kg_m2: float | None,
    native_solref: str,
    seat_x_m: float | None = None,
    home_qpos: list[float] | None = None,
    driven: bool = False,
) -> str:
    """The quarter- and half-car MJCF: carriage on a forward slide, body heave (and pitch), wheels.

    ``driven``: the vehicle drives itself (``drive="torque"``): its forward slide has
    no armature and each wheel carrier is compliant fore and aft. Otherwise the
    slide's armature keeps the speed (the report's constant speed) and the carriers are rigid.

    Body origin at its centre of gravity, at the front corner's static height over
    flat bare ground, so that qpos0 is the rest pose of the quarter-car (the
    half-car's lighter rear tyre deflects less, so its body pitches a little at
    rest). The suspension springref preloads each spring with its corner's sprung
    weight. ``home_qpos`` (all nq entries, from ``home_keyframe_qpos``) adds the ``home``
    keyframe; runs build the vehicle without one and set their own initial state.
    """
    pitch = ['<joint name="pitch" type="hinge" axis="0 1 0"/>'] if pitch_inertia_kg_m2 is not None else []
    # Roll and yaw take the pitch value: they do not move, it only keeps the inertia valid.
    inertia = " ".join([_f(pitch_inertia_kg_m2 if pitch_inertia_kg_m2 is not None else 100.0)] * 3)
    chassis = [
        '<joint name="heave" type="slide" axis="0 0 1"/>',
        *pitch,
        f'<inertial pos="0 0 0" mass="{_f(sprung_mass_kg)}" diaginertia="{inertia}"/>',
        _chassis_box(CHASSIS_HALF_SIZE_M["half" if pitch_inertia_kg_m2 else "quarter"], 0.1),
    ]
    sensors = []
    if seat_x_m is not None:
        chassis.append(f'<site name="seat" pos="{_f(seat_x_m)} 0 0" size="0.05" rgba="1 0 0 1"/>')
        sensors.append('<framelinacc name="seat_acc" objtype="site" objname="seat"/>')
    return _vehicle_document(name, wheels, chassis, native_solref, home_qpos, driven, sensors=sensors)


def _chassis_box(half_size: tuple[float, float, float], z_m: float) -> str:
    return (
        f'<geom name="chassis_box" class="visual" type="box" size="{" ".join(_f(s) for s in half_size)}"\n'
        f'  pos="0 0 {_f(z_m)}" rgba="0.45 0.5 0.35 1"/>'
    )


def _vehicle_document(
    name: str,
    wheels: list[WheelSpec],
    chassis: list[str],
    native_solref: str,
    home_qpos: list[float] | None,
    driven: bool,
    after_wheels: Sequence[str] = (),
    tendons: Sequence[str] = (),
    sensors: Sequence[str] = (),
    chassis_sensor_objtype: str = "body",
) -> str:
    """The MJCF every model shares: the carriage on its forward slide, the chassis body and its wheels.

    ``chassis``: the chassis body's joints, inertial, geoms and sites (before the
    wheels), ``after_wheels``: its further child bodies; ``tendons`` and ``sensors``
    follow the wheels' own. Lines without indentation: the document indents them.
    The chassis origin sits at the front(-left) corner's static height (``vehicle_xml``).
    """
    corner = wheels[0].corner
    body_z = corner.tire_radius_m - corner.static_tire_deflection_m + corner.ride_height_m
    chassis_xml = "".join(f"        {line}\n" for text in chassis for line in text.split("\n"))
    wheel_xml = "\n".join(_wheel_xml(w, native_solref, "        ", driven) for w in wheels)
    after_xml = "".join(f"\n        {line}" for text in after_wheels for line in text.split("\n"))
    travel_armature = "" if driven else f' armature="{_f(TRAVEL_ARMATURE_KG)}"'
    # Sensors give per-step outputs of a native rollout (values at the state a step starts from).
    sensor_lines = [f'<framepos name="{w.prefix}wheel_pos" objtype="body" objname="{w.prefix}wheel"/>' for w in wheels]
    sensor_lines += [
        f'<framelinacc name="{w.prefix}wheel_acc" objtype="body" objname="{w.prefix}wheel"/>' for w in wheels
    ]
    sensor_lines.append(f'<framelinacc name="chassis_acc" objtype="{chassis_sensor_objtype}" objname="chassis"/>')
    sensor_lines += sensors
    sensor_xml = "\n".join(f"    {line}" for line in sensor_lines)
    tendon_xml = "".join(f"\n    {line}" for text in tendons for line in text.split("\n"))
    tendon_block = f"  <tendon>{tendon_xml}\n  </tendon>\n" if tendons else ""
    keyframe = ""
    if home_qpos is not None:
        # 15 digits write each entry exactly as home_keyframe_qpos rounded it; + 0.0 writes 0, not -0
        qpos = " ".join(f"{q + 0.0:.15g}" for q in home_qpos)
        keyframe = f'  <keyframe>\n    <key name="home" qpos="{qpos}"/>\n  </keyframe>\n'
    return f"""<!-- Generated by `snowcontact generate-models` from snowcontact.params: do not edit. -->
<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(DEFAULT_DT_S)}" integrator="RK4" gravity="0 0 {_f(-STANDARD_GRAVITY_MPS2)}"
    tolerance="{NATIVE_SOLVER_TOLERANCE:g}"/>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="tire">
      <!-- priority: the tyre's condim, solref and solimp hold against any ground, not a mix with its defaults -->
      <geom contype="1" conaffinity="0" condim="1" priority="1" group="3" solimp="{NATIVE_TIRE_SOLIMP}"
        rgba="0 0 0 0"/>
    </default>
  </default>
  <worldbody>
    <body name="carriage">
      <joint name="travel" type="slide" axis="1 0 0"{travel_armature}/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <body name="chassis" pos="0 0 {_f(body_z)}">
{chassis_xml}{wheel_xml}{after_xml}
      </body>
    </body>
  </worldbody>
{tendon_block}  <sensor>
{sensor_xml}
  </sensor>
{keyframe}</mujoco>
"""


def quarter_car_xml(
    corner: VehicleCorner, native_solref: str, home_qpos: list[float] | None = None, driven: bool = False
) -> str:
    wheels = [WheelSpec("", 0.0, corner)]
    return vehicle_xml(
        "hmmwv_quarter", wheels, corner.sprung_mass_kg, None, native_solref, home_qpos=home_qpos, driven=driven
    )


def half_car_xml(half: HalfCar, native_solref: str, home_qpos: list[float] | None = None, driven: bool = False) -> str:
    front_x = half.cg_behind_front_axle_m
    rear_x = front_x - half.wheelbase_m
    wheels = [WheelSpec("front_", front_x, half.front), WheelSpec("rear_", rear_x, half.rear)]
    seat_x = front_x - half.seat_behind_front_axle_m
    return vehicle_xml(
        "hmmwv_half", wheels, half.sprung_mass_kg, half.pitch_inertia_kg_m2, native_solref, seat_x, home_qpos, driven
    )


FULL_CAR_WHEELS = ("front_left_", "front_right_", "rear_left_", "rear_right_")
"""Wheel name prefixes of the full car, in body order; left is +y."""
CAB_JOINTS = ("cab_heave", "cab_pitch", "cab_roll")
"""The cab's joints on its mounts, relative to the frame, at the cab's centre of mass."""


def full_car_xml(
    full: FullCar,
    native_solref: str,
    home_qpos: list[float] | None = None,
    driven: bool = False,
    cab_mounts: bool = True,
) -> str:
    """The four-wheel MJCF: the frame heaves, pitches and rolls; the cab rides on it on four body mounts.

    Joints from the world: ``travel``, then ``heave`` (slide z), ``pitch`` (hinge y),
    ``roll`` (hinge x; positive raises the left side, +y) of the frame at the body's
    centre of mass, then each corner's chain as in the half-car (``longitudinal`` if
    driven, ``suspension``, ``spin``). The frame carries the body less the cab, its
    centre of mass and inertia (``FullCar.frame_inertia_kg_m2``) such that frame and
    cab together are the body: the corner loads and the front/rear split are the half-car's.

    ``cab_mounts``: the cab has its own heave, pitch and roll on the frame (``CAB_JOINTS``,
    at its centre of mass) and stands on four spatial tendons, one per mount,
    frame site to cab-floor site, with each mount's stiffness and damping. Tendons
    rather than joint stiffness: they act at the mounts, so the cab's heave, pitch
    and roll couple through the mount positions as four real mounts do, and each
    mount's length and force can be read. Each spring length is preloaded with a
    quarter of the cab's weight (the mounts are centred under it), so the cab rests
    at its design height. Without mounts the cab is welded to the frame: one rigid body.

    Sensors as in the half-car (``chassis_acc`` at the body's centre of mass, the
    frame's origin), plus ``cab_acc`` at the cab's centre of mass and ``seat_acc`` at
    the driver seat, a site in the cab.
    """
    front_x = full.cg_behind_front_axle_m
    rear_x = front_x - full.wheelbase_m
    side_y = full.track_width_m / 2
    wheels = [
        WheelSpec(prefix, x, corner, y)
        for prefix, x, y, corner in zip(
            FULL_CAR_WHEELS,
            (front_x, front_x, rear_x, rear_x),
            (side_y, -side_y, side_y, -side_y),
            full.corners,
            strict=True,
        )
    ]
    frame_x, _, frame_z = full.frame_offset_m
    ixx, iyy, izz, ixz = full.frame_inertia_kg_m2
    cab_x, _, cab_z = full.cab_offset_m
    along, across = (s / 2 for s in full.mount_spacing_m)
    mounts = [
        (p.removesuffix("_"), sx * along, sy * across)
        for p, sx, sy in zip(FULL_CAR_WHEELS, (1, 1, -1, -1), (1, -1, 1, -1), strict=True)
    ]
    floor_z = -full.mount_drop_m
    chassis = [
        '<joint name="heave" type="slide" axis="0 0 1"/>',
        '<joint name="pitch" type="hinge" axis="0 1 0"/>',
        '<joint name="roll" type="hinge" axis="1 0 0"/>',
        f'<inertial pos="{_f(frame_x)} 0 {_f(frame_z)}" mass="{_f(full.frame_mass_kg)}"'
        f' fullinertia="{_f(ixx)} {_f(iyy)} {_f(izz)} 0 {_f(ixz)} 0"/>',
        _chassis_box(CHASSIS_HALF_SIZE_M["full"], frame_z),
    ]
    cab = [f'<body name="cab" pos="{_f(cab_x)} 0 {_f(cab_z)}">']
    tendons = []
    if cab_mounts:
        cab += [
            '  <joint name="cab_heave" type="slide" axis="0 0 1"/>',
            '  <joint name="cab_pitch" type="hinge" axis="0 1 0"/>',
            '  <joint name="cab_roll" type="hinge" axis="1 0 0"/>',
        ]
        # A mount pushes with a quarter of the cab's weight at its design height (a compressed spring).
        preload_m = full.cab_mass_kg * STANDARD_GRAVITY_MPS2 / 4 / full.mount_stiffness_n_per_m
        for name, x, y in mounts:
            frame_at = f"{_f(cab_x + x)} {_f(y)} {_f(cab_z + floor_z - full.mount_height_m)}"
            chassis.append(f'<site name="{name}_mount_frame" pos="{frame_at}" size="0.03" rgba="0.2 0.2 0.8 1"/>')
            tendons += [
                f'<spatial name="{name}_mount" stiffness="{_f(full.mount_stiffness_n_per_m)}"'
                f' damping="{_f(full.mount_damping_n_s_per_m)}"'
                f' springlength="{_f(full.mount_height_m + preload_m)}" width="0.02" rgba="0.2 0.2 0.8 1">',
                f'  <site site="{name}_mount_frame"/>',
                f'  <site site="{name}_mount_cab"/>',
                "</spatial>",
            ]
    cab_xx, cab_yy, cab_zz = full.cab_inertia_kg_m2
    # The drawn cab is the uniform box of its inertia (I_yy + I_zz - I_xx = m L^2 / 6, and so on).
    box = [
        math.sqrt(1.5 * (a + b - c) / full.cab_mass_kg)
        for a, b, c in ((cab_yy, cab_zz, cab_xx), (cab_xx, cab_zz, cab_yy), (cab_xx, cab_yy, cab_zz))
    ]
    cab += [
        f'  <inertial pos="0 0 0" mass="{_f(full.cab_mass_kg)}" diaginertia="{_f(cab_xx)} {_f(cab_yy)} {_f(cab_zz)}"/>',
        f'  <geom name="cab_box" class="visual" type="box" size="{" ".join(_f(h) for h in box)}"'
        ' rgba="0.5 0.55 0.4 1"/>',
        f'  <site name="seat" pos="{_f(front_x - full.seat_behind_front_axle_m - cab_x)}'
        f' {_f(full.seat_left_of_centre_m)} {_f(-cab_z)}" size="0.05" rgba="1 0 0 1"/>',
    ]
    if cab_mounts:
        cab += [
            f'  <site name="{name}_mount_cab" pos="{_f(x)} {_f(y)} {_f(floor_z)}" size="0.03" rgba="0.2 0.2 0.8 1"/>'
            for name, x, y in mounts
        ]
    cab.append("</body>")
    sensors = [
        '<framelinacc name="seat_acc" objtype="site" objname="seat"/>',
        '<framelinacc name="cab_acc" objtype="body" objname="cab"/>',
    ]
    return _vehicle_document(
        "hmmwv_full",
        wheels,
        chassis,
        native_solref,
        home_qpos,
        driven,
        after_wheels=["\n".join(cab)],
        tendons=tendons,
        sensors=sensors,
        # The frame's inertial frame is off the body's centre of mass: read the chassis at its origin.
        chassis_sensor_objtype="xbody",
    )


def scene_xml(
    vehicle_file: str,
    bump: CircularBump | None = None,
    bump_mesh_file: str | None = None,
    snow_depth_m: float = 0.0,
    track_length_m: float = 40.0,
) -> str:
    """A scene: ground plane, optional bump mesh and snow slab, the included vehicle."""
    assets, geoms = [], []
    if bump is not None:
        assets.append(f'    <mesh name="bump" file="{bump_mesh_file}"/>')
        geoms.append(
            f'    <geom name="bump" type="mesh" mesh="bump" pos="{_f(bump.centre_m)} 0 0" rgba="0.9 0.8 0.1 1"/>'
        )
    if snow_depth_m > 0:
        geoms.append(
            f'    <geom name="snow" type="box" size="{_f(track_length_m / 2)} 2 {_f(snow_depth_m / 2)}"'
            f' pos="{_f(track_length_m / 2 - 5)} 0 {_f(snow_depth_m / 2)}" contype="0" conaffinity="0"'
            ' rgba="0.95 0.97 1 0.35"/>'
        )
    # Empty sections leave no blank lines behind.
    asset_block = "".join(f"\n{line}" for line in assets)
    geom_block = "".join(f"\n{line}" for line in geoms)
    return f"""<!-- Generated by `snowcontact generate-models`: do not edit. -->
<mujoco model="{Path(vehicle_file).stem} scene">
  <include file="{vehicle_file}"/>
  <compiler meshdir="assets"/>
  <visual>
    <global azimuth="90" elevation="-15"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.35 0.38" rgb2="0.3 0.3 0.33" width="300"
      height="300"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>{asset_block}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 10" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 0.05" material="grid" conaffinity="1"/>{geom_block}
  </worldbody>
</mujoco>
"""


def compile_scene(vehicle: str, scene: str, meshes: dict[str, bytes] | None = None):
    """Compile a scene XML that includes ``vehicle`` from strings, in memory."""
    import mujoco

    assets = {"vehicle.xml": vehicle.encode()}
    assets.update({f"assets/{name}": data for name, data in (meshes or {}).items()})
    return mujoco.MjModel.from_xml_string(scene, assets)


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


def wheel_prefixes(model) -> list[str]:
    """Name prefixes of a model's wheels (bodies named ``<prefix>wheel``), in body order."""
    names = [model.body(i).name for i in range(model.nbody)]
    return [name.removesuffix("wheel") for name in names if name.endswith("wheel")]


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


MODEL_README_HEADER = {
    "hmmwv_quarter": "HMMWV quarter-car: the report's left-front corner",
    "hmmwv_half": "HMMWV half-car: pitch-plane model, front and rear corners on one track",
    "hmmwv_full": "HMMWV full vehicle: four corners, body heave, pitch and roll, a cab on four body mounts",
}


def _parameter_rows(
    name: str, corner: VehicleCorner, half: HalfCar | None, full: FullCar | None = None
) -> list[tuple[str, str, str]]:
    rows = [
        ("sprung mass (front corner)", f"{corner.sprung_mass_kg:.1f} kg", "k_s / (2 pi 1.74 Hz)^2, report s. 4"),
        ("unsprung mass", f"{corner.unsprung_mass_kg:g} kg", "report s. 4 (estimate)"),
        ("suspension spring k_s", f"{corner.spring_stiffness_n_per_m:g} N/m", "report s. 4 (vehicle scales)"),
        ("suspension damper c_s", f"{corner.damping_n_s_per_m:g} N s/m", "report s. 4 (selected)"),
        ("tyre stiffness k_u", f"{corner.tire_stiffness_n_per_m:g} N/m", "report s. 4 (vehicle scales)"),
        ("tyre radius", f"{corner.tire_radius_m:g} m", "37x12.5R16.5, public HMMWV models (assumption)"),
        ("tyre width", f"{corner.tire_width_m:g} m", "report s. 4"),
        ("ride height, wheel centre to body", f"{corner.ride_height_m:g} m", "assumption (offsets only)"),
        ("carrier share of unsprung mass", f"{CARRIER_MASS_FRACTION:g}", "assumption (no effect on heave)"),
        ("native tyre solimp", NATIVE_TIRE_SOLIMP, "constant low impedance: a linear spring, 0.2 kg added mass"),
        ("native tyre damping ratio", f"{NATIVE_TIRE_DAMPING_RATIO:g}", "assumption"),
        ("solver tolerance", f"{NATIVE_SOLVER_TOLERANCE:g}", "MuJoCo's 1e-8 against the vehicle, not the armature"),
        ("forward slide armature", f"{TRAVEL_ARMATURE_KG:g} kg", "constant speed, model-notes s. 10"),
        ("gravity", f"{STANDARD_GRAVITY_MPS2} m/s^2", "standard gravity"),
    ]
    if half is not None:
        rows += [
            ("body mass (one side)", f"{half.sprung_mass_kg:.1f} kg", "front carries the report's corner, notes s. 8"),
            ("wheelbase", f"{half.wheelbase_m:g} m", "public HMMWV data (Aardema, TACOM TR 13337)"),
            ("CG behind front axle", f"{half.cg_behind_front_axle_m:g} m", "same source"),
            ("pitch inertia", f"{half.pitch_inertia_kg_m2:.0f} kg m^2", "radius of gyration 1.19 m, same source"),
            ("rear sprung mass", f"{half.rear.sprung_mass_kg:.1f} kg", "statics"),
            ("rear spring", f"{half.rear.spring_stiffness_n_per_m:.0f} N/m", "same 1.74 Hz corner frequency"),
            ("driver seat behind front axle", f"{half.seat_behind_front_axle_m:g} m", "assumption"),
        ]
    if full is not None:
        chrono = f"Project Chrono HMMWV_Chassis: {CHRONO_HMMWV_CHASSIS_MASS_KG:,g} kg"
        chrono_xx, _, chrono_zz = CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2
        cab_xx, cab_yy, cab_zz = full.cab_inertia_kg_m2
        frame_x, _, frame_z = full.frame_offset_m
        rows += [
            ("track width", f"{full.track_width_m:g} m", "commonly published M998 data (71.6 in)"),
            ("body mass, both sides, cab included", f"{full.sprung_mass_kg:.1f} kg", "twice the half-car"),
            ("body pitch inertia, both sides", f"{full.pitch_inertia_kg_m2:.0f} kg m^2", "twice the half-car"),
            (
                "body roll inertia",
                f"{full.roll_inertia_kg_m2:.0f} kg m^2",
                f"radius of gyration {math.sqrt(full.roll_inertia_kg_m2 / full.sprung_mass_kg):.3f} m,"
                f" {chrono}, I_xx {chrono_xx:,g} kg m^2",
            ),
            (
                "body yaw inertia",
                f"{full.yaw_inertia_kg_m2:.0f} kg m^2",
                f"radius of gyration {math.sqrt(full.yaw_inertia_kg_m2 / full.sprung_mass_kg):.3f} m,"
                f" {chrono}, I_zz {chrono_zz:,g} kg m^2 (no yaw joint)",
            ),
            (
                "cab mass",
                f"{full.cab_mass_kg:.1f} kg",
                f"{full.cab_mass_kg / full.sprung_mass_kg:.0%} of the body (assumption)",
            ),
            ("cab centre of mass behind front axle", f"{full.cab_behind_front_axle_m:g} m", "assumption"),
            ("cab centre of mass above the body's", f"{full.cab_height_above_cg_m:g} m", "assumption"),
            (
                "cab inertia (roll, pitch, yaw)",
                f"{cab_xx:.0f}, {cab_yy:.0f}, {cab_zz:.0f} kg m^2",
                "uniform box of the drawn cab (assumption)",
            ),
            (
                "frame mass, centre of mass from the body's",
                f"{full.frame_mass_kg:.1f} kg, x {frame_x:+.4g} m, z {frame_z:+.4g} m",
                "the body less the cab (statics)",
            ),
            (
                "body mounts",
                f"4, {full.mount_spacing_m[0]:g} m x {full.mount_spacing_m[1]:g} m, {full.mount_height_m:g} m high",
                "centred under the cab, at its floor (assumption)",
            ),
            (
                "mount stiffness, each",
                f"{full.mount_stiffness_n_per_m:.0f} N/m",
                f"cab heave {full.cab_frequency_hz:g} Hz on its mounts (assumption)",
            ),
            (
                "mount damping, each",
                f"{full.mount_damping_n_s_per_m:.0f} N s/m",
                f"damping ratio {full.cab_damping_ratio:g} (assumption: rubber)",
            ),
            ("driver seat left of centre", f"{full.seat_left_of_centre_m:g} m", "a quarter of the track (assumption)"),
        ]
    return rows


def _scene_description(scene: str) -> str:
    if scene == "scene.xml":
        return "flat bare ground"
    if scene == "scene_snow.xml":
        return (
            f"flat ground under a {SNOW_VISUAL_DEPTH_M * 100:g} cm snow slab, drawn only (no collision):"
            " snow forces come from snowcontact's `wong` mode"
        )
    bump = scene.removeprefix("scene_").removesuffix(".xml")
    return f"bare ground with report table-1 bump `{bump}` (`assets/{bump}.stl`), leading edge at x = 2 m"


def _model_readme(
    name: str,
    corner: VehicleCorner,
    half: HalfCar | None,
    solref: str,
    scenes: list[str],
    home: list[float],
    full: FullCar | None = None,
) -> str:
    table = "\n".join(f"| {a} | {b} | {c} |" for a, b, c in _parameter_rows(name, corner, half, full))
    scene_list = "\n".join(f"- `{s}`: {_scene_description(s)}" for s in scenes)
    # Keyframe entries follow the joint order of the vehicle XML: travel, heave, then pitch on the
    # half-car, pitch and roll on the full car.
    offset = f"heave {home[1] * 1000:+.3g} mm" + (f", pitch {home[2] * 1000:+.3g} mrad" if half else "")
    if full is not None:
        # The model is symmetric: its roll at rest is round-off, not a number to print.
        offset += ", roll below 1e-12 rad" if abs(home[3]) < 1e-12 else f", roll {home[3] * 1000:+.3g} mrad"
    why = (
        "the lighter rear tyre deflects less than the front one, which sets the body height"
        if half
        else "the solref, written to 8 digits, gives the report's tyre deflection to round-off"
    )
    chrono = ""
    if full is not None:
        chrono = (
            "\nThe body's roll and yaw inertia: Project Chrono's HMMWV model"
            " (`src/chrono_models/vehicle/hmmwv/HMMWV_Chassis.cpp`)."
        )
    model = f"""The body rides on a forward slide (`travel`, huge armature: constant speed), heaves
(`heave`{", and pitches about its CG (`pitch`)" if half else ""}); each unsprung
mass moves on a suspension slide whose spring is preloaded by `springref` with
its corner's sprung weight; each wheel spins on a hinge."""
    if full is not None:
        model = f"""The frame rides on a forward slide (`travel`, huge armature: constant speed), heaves
(`heave`), pitches (`pitch`, about y) and rolls (`roll`, about x: positive lifts the
left side, +y) about the body's centre of mass. The four corners (`front_left_`,
`front_right_`, `rear_left_`, `rear_right_`, left at y = +{full.track_width_m / 2:g} m) are the
half-car's: each unsprung mass moves on a suspension slide whose spring is preloaded by
`springref` with its corner's sprung weight; each wheel spins on a hinge.

The cab (`cab`) has its own heave, pitch and roll on the frame (`cab_heave`,
`cab_pitch`, `cab_roll`, at its centre of mass) and stands on four body mounts: the
spatial tendons `*_mount`, frame site to cab-floor site, each with the mount's
stiffness and damping and a spring length preloaded with a quarter of the cab's weight,
so the cab rests at its design height. The frame carries the body less the cab, so that
frame and cab together are the half-cars' body (mass, centre of mass and pitch
inertia) with Project Chrono's roll and yaw gyration radii. `snowcontact.multibody.mjcf.full_car_xml(...,
cab_mounts=False)` welds the cab to the frame (one rigid body). The driver seat (`seat`,
sensor `seat_acc`) is a site in the cab; `cab_acc` reads the cab's centre of mass,
`chassis_acc` the body's (the frame's origin)."""
    return f"""<!-- Generated by `snowcontact generate-models`: do not edit. -->
# {MODEL_README_HEADER[name]}

Requires MuJoCo 4.0 or later.

Generated from `snowcontact/params.py` (one source of truth with the analytic
model); `tests/test_models.py` fails when this folder differs from a fresh
generation. Source: Bodie et al., *Snow-Covered Obstacles' Effect on Vehicle
Mobility*, ERDC 2020, and `model-notes.md` for the numbers the report leaves open.{chrono}

## Files

- `{name}.xml`: the vehicle (bodies, joints, tyre colliders, sensors, `home` keyframe)
{scene_list}
- `assets/`: the bump meshes (`bump*.stl`), used by the bump scenes
- `LICENSE`: MIT licence of this folder
- `README.md`: this file; `CHANGELOG.md`: changes to the model

Every scene includes `{name}.xml`. Open one with
`python -m mujoco.viewer --mjcf=models/{name}/scene.xml`.

## Model

{model}

Ground contact: the `tire_collider` sphere (radius = tyre radius) collides with
the ground and bump meshes for `native` contact: frictionless (condim 1; its
priority keeps its condim, solref and solimp against the ground's defaults), with
the constant impedance of solimp `{NATIVE_TIRE_SOLIMP}` and the direct solref
`{solref}`, which make it the report's tyre spring k_u: static deflection
(m_s + m_u) g / k_u and wheel hop at sqrt((k_s + k_u) / m_u) / 2 pi
(`snowcontact.multibody.mjcf.native_solref` derives it). The solver's `tolerance`
is scaled down against the travel slide's armature. In `wong` mode snowcontact
disables MuJoCo contact and sets each wheel's normal force from the snow law in a
passive callback.

Keyframe `home`: the static equilibrium on flat bare ground under native
contact, at rest (zero velocity), solved on the compiled model so that qacc = 0;
load it with `mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)`.
It differs from qpos0 by {offset},
as {why}.
snowcontact's runs set their own initial state, rolling at the scenario speed.

Bumps: circular-chord prisms of report table 1, 365.8 cm long, built with trimesh
(`assets/bump*.stl`).

| parameter | value | source |
|---|---|---|
{table}
"""


def generated_files() -> dict[str, bytes]:
    """Every generated file under ``models/``, by path relative to it."""
    corner = VEHICLES["hmmwv"]
    half = HalfCar.from_front_corner(corner)
    files: dict[str, bytes] = {}
    meshes = {f"{n}.stl": mesh_bytes(bump_mesh(p.placed(0.0))) for n, p in OBSTACLES.items()}
    full = FullCar.from_half_car(half)
    builders = {
        "hmmwv_quarter": (lambda solref, home=None: quarter_car_xml(corner, solref, home), None, None),
        "hmmwv_half": (lambda solref, home=None: half_car_xml(half, solref, home), half, None),
        "hmmwv_full": (lambda solref, home=None: full_car_xml(full, solref, home), half, full),
    }
    for name, (make_xml, half_car, full_car) in builders.items():
        solref = native_solref(make_xml, corner)
        home = home_keyframe_qpos(make_xml(solref))
        files[f"{name}/{name}.xml"] = make_xml(solref, home).encode()
        files[f"{name}/scene.xml"] = scene_xml(f"{name}.xml").encode()
        scenes = ["scene.xml"]
        for bump_name, preset in OBSTACLES.items():
            scene = f"scene_{bump_name}.xml"
            files[f"{name}/{scene}"] = scene_xml(f"{name}.xml", preset.placed(2.0), f"{bump_name}.stl").encode()
            files[f"{name}/assets/{bump_name}.stl"] = meshes[f"{bump_name}.stl"]
            scenes.append(scene)
        files[f"{name}/scene_snow.xml"] = scene_xml(f"{name}.xml", snow_depth_m=SNOW_VISUAL_DEPTH_M).encode()
        scenes.append("scene_snow.xml")
        files[f"{name}/README.md"] = _model_readme(name, corner, half_car, solref, scenes, home, full_car).encode()
        files[f"{name}/LICENSE"] = MODEL_LICENSE.encode()
    return files


def write_models(root: Path = MODELS_DIR) -> list[Path]:
    written = []
    for relative, content in generated_files().items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
        written.append(path)
    return written
