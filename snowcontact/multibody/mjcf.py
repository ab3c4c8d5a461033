"""MJCF building: the vehicle and scene documents and their meshes, from a vehicle of ``snowcontact.vehicles``.

``quarter_car_xml``, ``half_car_xml`` and ``full_car_xml`` write a vehicle's MJCF
(``_vehicle_document`` what they share), ``scene_xml`` a scene that includes it, ``mesh_bytes`` a
bump mesh as STL, and ``compile_scene`` compiles them in memory. Runs build them for their own
vehicle and scenario; ``calibration`` solves what needs the compiled model (the tyre solref, the
``home`` keyframe) and ``publish`` writes the ``models/`` folders of the presets.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import trimesh

from snowcontact.params import LONGITUDINAL_DAMPING_RATIO, LONGITUDINAL_STIFFNESS_N_PER_M, STANDARD_GRAVITY_MPS2
from snowcontact.scenario import DEFAULT_DT_S
from snowcontact.terrain import CircularBump
from snowcontact.vehicles import FullCar, HalfCar, VehicleCorner

TRAVEL_ARMATURE_KG = 1e9
"""Armature on the forward slide: keeps the speed constant ([N] section 10 in ``params``)."""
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
    weight. ``home_qpos`` (all nq entries, from ``calibration.home_keyframe_qpos``) adds
    the ``home`` keyframe; runs build the vehicle without one and set their own initial state.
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
    # Sensors give the step loops their per-step outputs (values at the state a step starts from).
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
    snow_contact_tracks: int = 0,
    snow_contact_configs: Sequence[dict[str, str]] = (),
    start_key: tuple[str, Sequence[float], Sequence[float]] | None = None,
) -> str:
    """A scene: ground plane, optional bump mesh and snow slab, the included vehicle; with
    ``snow_contact_tracks`` that many unconfigured instances of the snow contact plugin (``multibody.plugin``),
    one per wheel track, which snowcontact binds; with ``snow_contact_configs`` one instance per track that binds
    itself from these ``<config>`` keys (``plugin.scene_config``), MuJoCo's own contact off. ``start_key``:
    a keyframe (name, qpos, qvel) the run starts from."""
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
    extension = ""
    if snow_contact_tracks:
        instances = "".join(f'\n      <instance name="snow_track{i}"/>' for i in range(snow_contact_tracks))
        extension = f'\n  <extension>\n    <plugin plugin="snowcontact.wong">{instances}\n    </plugin>\n  </extension>'
    if snow_contact_configs:
        instances = "".join(
            f'\n      <instance name="snow_track{i}">'
            + "".join(f'\n        <config key="{key}" value="{value}"/>' for key, value in config.items())
            + "\n      </instance>"
            for i, config in enumerate(snow_contact_configs)
        )
        extension = (
            '\n  <option>\n    <flag contact="disable"/>\n  </option>'
            f'\n  <extension>\n    <plugin plugin="snowcontact.wong">{instances}\n    </plugin>\n  </extension>'
        )
    keyframe = ""
    if start_key is not None:
        name, qpos, qvel = start_key
        # 12 digits: the same file on every machine (see plugin.scene_config)
        numbers = [" ".join(f"{v + 0.0:.12g}" for v in values) for values in (qpos, qvel)]
        keyframe = f'\n  <keyframe>\n    <key name="{name}" qpos="{numbers[0]}" qvel="{numbers[1]}"/>\n  </keyframe>'
    return f"""<!-- Generated by `snowcontact generate-models`: do not edit. -->
<mujoco model="{Path(vehicle_file).stem} scene">
  <include file="{vehicle_file}"/>{extension}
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
  </worldbody>{keyframe}
</mujoco>
"""


def compile_scene(vehicle: str, scene: str, meshes: dict[str, bytes] | None = None):
    """Compile a scene XML that includes ``vehicle`` from strings, in memory."""
    import mujoco

    assets = {"vehicle.xml": vehicle.encode()}
    assets.update({f"assets/{name}": data for name, data in (meshes or {}).items()})
    return mujoco.MjModel.from_xml_string(scene, assets)


def wheel_prefixes(model) -> list[str]:
    """Name prefixes of a model's wheels (bodies named ``<prefix>wheel``), in body order."""
    names = [model.body(i).name for i in range(model.nbody)]
    return [name.removesuffix("wheel") for name in names if name.endswith("wheel")]
