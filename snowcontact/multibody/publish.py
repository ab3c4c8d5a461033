"""The model folders: ``models/hmmwv_quarter``, ``models/hmmwv_half`` and ``models/hmmwv_full``.

``snowcontact generate-models`` (``write_models``) writes them from the presets of
``snowcontact.vehicles`` and the table-1 bumps, so the numbers have one home
(``snowcontact.params``); a test fails when the committed files differ from a fresh
generation (``generated_files``). Layout (MuJoCo Menagerie): each folder holds the vehicle
XML (with a ``home`` keyframe), ``scene.xml`` and ``scene_*.xml`` that include it,
``assets/`` meshes, ``README.md`` (with its parameter table) and ``LICENSE``.
"""

from __future__ import annotations

import math
from pathlib import Path

from snowcontact.multibody.calibration import NATIVE_TIRE_DAMPING_RATIO, home_keyframe_qpos, native_solref
from snowcontact.multibody.mjcf import (
    CARRIER_MASS_FRACTION,
    NATIVE_SOLVER_TOLERANCE,
    NATIVE_TIRE_SOLIMP,
    TRAVEL_ARMATURE_KG,
    full_car_xml,
    half_car_xml,
    mesh_bytes,
    quarter_car_xml,
    scene_xml,
)
from snowcontact.params import CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2, CHRONO_HMMWV_CHASSIS_MASS_KG, STANDARD_GRAVITY_MPS2
from snowcontact.terrain import OBSTACLES, bump_mesh
from snowcontact.vehicles import VEHICLES, FullCar, HalfCar, VehicleCorner

SOURCE_TREE = Path(__file__).resolve().parents[2]
MODELS_DIR = SOURCE_TREE / "models"
"""The committed models of a source checkout (an installed package has none: pass a folder)."""


def in_source_tree() -> bool:
    """Whether this snowcontact runs from its source checkout (an editable install), which holds ``models/``."""
    return (SOURCE_TREE / "pyproject.toml").is_file() and MODELS_DIR.is_dir()


SNOW_VISUAL_DEPTH_M = 0.145
"""Depth of the snow in ``scene_snow.xml`` (drawn) and ``scene_snow_bump1.xml`` (the report's test depth)."""
SNOW_BUMP_SCENE = "scene_snow_bump1.xml"
FOLDER_MODELS = {"hmmwv_quarter": "quarter-mujoco", "hmmwv_half": "half-mujoco", "hmmwv_full": "full-mujoco"}
"""The snowcontact model each folder's vehicle is."""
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
        ("forward slide armature", f"{TRAVEL_ARMATURE_KG:g} kg", "constant speed (readings N10)"),
        ("gravity", f"{STANDARD_GRAVITY_MPS2} m/s^2", "standard gravity"),
    ]
    if half is not None:
        rows += [
            (
                "body mass (one side)",
                f"{half.sprung_mass_kg:.1f} kg",
                "front carries the report's corner (readings N8)",
            ),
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


def snow_bump_run(folder: str):
    """The run ``scene_snow_bump1.xml`` of a model folder stands for: report bump 1 under 14.5 cm of plastic snow
    at the report's density, the default radial tyre on the folder's constant-speed vehicle (its travel slide
    keeps the speed), as ``runs.resolve_run`` resolves it."""
    from snowcontact.runs import resolve_run
    from snowcontact.scenario import obstacle_scenario
    from snowcontact.snow import SnowCover
    from snowcontact.tire import VehicleSetup

    scenario = obstacle_scenario(VEHICLES["hmmwv"], "bump1", snow=SnowCover(SNOW_VISUAL_DEPTH_M, memory="plastic"))
    return resolve_run(scenario, FOLDER_MODELS[folder], "wong", VehicleSetup(drive="constant-speed"))


def snow_bump_scene(folder: str) -> str:
    """``scene_snow_bump1.xml``: ``snow_bump_run`` as a scene any MuJoCo program steps once the snow contact
    plugin is loaded (``scenes.configured_scene_xml``), on the folder's vehicle and bump mesh."""
    from snowcontact.multibody.scenes import configured_scene_xml

    return configured_scene_xml(snow_bump_run(folder), f"{folder}.xml", "bump1.stl")


def _scene_description(scene: str) -> str:
    if scene == "scene.xml":
        return "flat bare ground"
    if scene == SNOW_BUMP_SCENE:
        return (
            f"report bump `bump1` (leading edge at x = 5 m) under {SNOW_VISUAL_DEPTH_M * 100:g} cm of plastic snow"
            " (0.25 g/cm^3), the ground force from the snow contact plugin `snowcontact.wong` (radial tyre, ruts"
            " growing); load `snowcontact.plugin_path()` first, then start from the keyframe `start`"
        )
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
    speed_kmh = snow_bump_run(name).scenario.speed_mps * 3.6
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

Generated from `snowcontact/params.py` and `snowcontact/vehicles.py` (one source
of truth with the analytic model); `tests/test_models.py` fails when this folder
differs from a fresh generation. Source: Bodie et al., *Snow-Covered Obstacles'
Effect on Vehicle Mobility*, ERDC 2020, and for the numbers the report leaves open
the project README's "Readings of the report" (N2-N12) and the table below.{chrono}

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
(`snowcontact.multibody.calibration.native_solref` derives it). The solver's
`tolerance` is scaled down against the travel slide's armature. In `wong` mode
MuJoCo contact is off and the snow contact plugin `snowcontact.wong` (built with
snowcontact) gives each wheel its ground force. `{SNOW_BUMP_SCENE}` configures the
plugin itself (its `<config>` keys; `import mujoco` loads it where snowcontact is
installed, elsewhere `mujoco.mj_loadPluginLibrary(snowcontact.plugin_path())`), so
plain `mj_step` drives the car over the bump, the wheels sinking and the ruts growing
in the plugin state. Start it from its keyframe `start` (rolling at {speed_kmh:g} km/h):
`mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)`, or in
`python -m mujoco.viewer --mjcf=models/{name}/{SNOW_BUMP_SCENE}` set the
Simulation panel's Key to 1 and press Load key.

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
        files[f"{name}/{SNOW_BUMP_SCENE}"] = snow_bump_scene(name).encode()
        scenes += ["scene_snow.xml", SNOW_BUMP_SCENE]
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
