"""Scenes that bind the snow contact plugin themselves (MJCF ``<config>``), stepped by a stock MuJoCo loop.

No snowcontact code runs between ``MjModel.from_xml_path`` and the last ``mj_step``: the plugin samples the
scene's own ground geoms, lays the snow on them, presses its ruts in MuJoCo's plugin state and drives the
wheels. The same runs through ``simulate`` (snowcontact's track sampling, the bound plugin) are the reference:
on the plane the two agree to the 12 digits a scene writes its numbers with; over a bump the scene's ground is
its 48-facet mesh and the run's the exact circle, so they agree to a fraction of a percent.
"""

from __future__ import annotations

import copy
import re
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from snowcontact import SnowCover, VehicleSetup, obstacle_scenario, simulate, vehicle
from snowcontact.multibody import mjcf, scenes
from snowcontact.multibody.plugin import (
    MAX_WHEELS,
    OUTPUT_NAMES,
    STATE_INTEGRAL,
    STATE_SIZE,
    SwBinding,
    instance_config,
)
from snowcontact.multibody.publish import FOLDER_MODELS, MODELS_DIR, SNOW_BUMP_SCENE, snow_bump_run
from snowcontact.runs import resolve_run

NORMAL, SINKAGE = OUTPUT_NAMES.index("normal_force_n"), OUTPUT_NAMES.index("sinkage_m")
RESISTANCE = OUTPUT_NAMES.index("motion_resistance_n")


def stock_run(mj_model: mujoco.MjModel, steps: int) -> tuple[dict[str, np.ndarray], mujoco.MjData]:
    """Each wheel's normal force, sinkage and motion resistance after every step, by wheel name (as
    ``Result.wheels``), read from the plugin state: mj_resetDataKeyframe to ``start``, then mj_step alone."""
    data = mujoco.MjData(mj_model)
    mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("start").id)
    outputs = []
    for _ in range(steps):
        mujoco.mj_step(mj_model, data)
        outputs.append(data.plugin_state.copy())
    states = np.array(outputs)
    wheels = {}
    for instance in range(mj_model.nplugin):
        names = instance_config(mj_model, instance)["wheels"].split()
        address = mj_model.plugin_stateadr[instance]
        for index, name in enumerate(names):
            wheel = name.removesuffix("wheel").removesuffix("_") or "front"  # the quarter-car's one wheel
            at = address + index
            wheels[wheel] = states[:, [at + column * MAX_WHEELS for column in (NORMAL, SINKAGE, RESISTANCE)]]
    return wheels, data


def _reference(run) -> dict[str, np.ndarray]:
    result = simulate(run.scenario, run.model.name, setup=run.setup)
    columns = ("normal_force_n", "sinkage_m", "motion_resistance_n")
    return {name: np.column_stack([w[c] for c in columns])[1:] for name, w in result.wheels.items()}


@pytest.mark.parametrize(
    "folder",
    [
        "hmmwv_quarter",
        pytest.param("hmmwv_half", marks=pytest.mark.slow),
        pytest.param("hmmwv_full", marks=pytest.mark.slow),
    ],
)
def test_the_snow_bump_scene_runs_in_a_stock_loop_as_simulate_runs_it(folder):
    """``models/*/scene_snow_bump1.xml`` in a stock loop against ``simulate`` of the run it stands for: every
    wheel's normal force within 1 % of its peak at every step (the mesh's facets), its peak within 0.3 %, and
    the ruts it leaves to 1 micrometre; the ruts grow in the plugin state as the wheels advance."""
    mj_model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / folder / SNOW_BUMP_SCENE))
    run = snow_bump_run(folder)
    reference = _reference(run)
    steps = min(len(r) for r in reference.values())
    stock, data = stock_run(mj_model, steps)
    assert sorted(stock) == sorted(reference)
    for name, expected in reference.items():
        force, peak = stock[name][:, 0], np.max(expected[:steps, 0])
        np.testing.assert_allclose(force, expected[:steps, 0], atol=0.01 * peak, err_msg=name)
        assert np.max(force) == pytest.approx(peak, rel=3e-3), name
        np.testing.assert_allclose(stock[name][-1, 1], expected[steps - 1, 1], atol=1e-6, err_msg=name)
        assert stock[name][-1, 1] > 0.05  # sunk into the 14.5 cm of snow
    config = instance_config(mj_model, 0)
    spacing, start, end = (float(config[k]) for k in ("rut_spacing_m", "track_start_m", "track_end_m"))
    nodes = int(np.ceil((end - start) / spacing)) + 1
    rut = data.plugin_state[mj_model.plugin_stateadr[0] + STATE_SIZE :][:nodes]  # the track's, then the met ruts
    pressed_to_m = start + spacing * np.flatnonzero(rut > 0.05).max()
    front_x = data.body(config["wheels"].split()[0]).xpos[0]
    assert pressed_to_m == pytest.approx(front_x, abs=0.3)  # the rut reaches the front wheel


def _edited_quarter_snow_scene(tmp_path, monkeypatch, key: str, value: str) -> mujoco.MjModel:
    """The quarter car's snow bump scene with one config key's value set, compiled from a copy of its folder (MuJoCo's
    warnings also go to MUJOCO_LOG.TXT in the working directory: the copy's)."""
    folder = tmp_path / "hmmwv_quarter"
    shutil.copytree(MODELS_DIR / "hmmwv_quarter", folder)
    scene = folder / SNOW_BUMP_SCENE
    text, count = re.subn(f'key="{key}" value="[^"]*"', f'key="{key}" value="{value}"', scene.read_text())
    assert count == 1
    scene.write_text(text)
    monkeypatch.chdir(tmp_path)
    return mujoco.MjModel.from_xml_path(str(scene))


def _plugin_warnings(capfd) -> list[str]:
    return [line for line in capfd.readouterr().err.splitlines() if "snowcontact.wong" in line]


@pytest.mark.parametrize(("depth_m", "warned"), [(0.145, False), (1.5, True)])
def test_a_scene_whose_keyframe_buries_the_wheels_warns_in_one_line_and_runs(
    tmp_path, monkeypatch, capfd, depth_m, warned
):
    """The quarter car's snow bump scene with its snow deepened to 1.5 m by hand: its keyframe, at rest on 14.5 cm,
    starts the wheel 1.4 m into the snow, its tyre crushed past its rim; the first step says so in one line (MuJoCo's
    warning) and the run goes on. The scene as published starts without it."""
    stock_run(_edited_quarter_snow_scene(tmp_path, monkeypatch, "snow_depth_m", str(depth_m)), 10)
    lines = _plugin_warnings(capfd)
    assert len(lines) == (1 if warned else 0)
    if warned:
        assert "wheel 'wheel' starts with its tyre deflected" in lines[0] and "past its rim" in lines[0]


def test_a_wheel_past_the_track_end_is_told_once_a_run(tmp_path, monkeypatch, capfd):
    """The track cut to end at x = 1 m, the wheel (from x = 0 at 8 km/h) passes it after 0.45 s: one warning line
    naming the wheel, the track and where, not one a step; the run goes on. Each run from the start tells it again:
    on one data reset to the keyframe, and in mujoco.rollout from the keyframe's state."""
    from mujoco import rollout

    mj_model = _edited_quarter_snow_scene(tmp_path, monkeypatch, "track_end_m", "1")
    data = mujoco.MjData(mj_model)
    for _ in range(2):
        mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("start").id)
        for _ in range(1500):
            mujoco.mj_step(mj_model, data)
        assert data.qpos[0] > 1.5
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("start").id)
    start = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, data, start, spec)
    for _ in range(2):
        rollout.rollout(mj_model, data, start[None], nstep=1500)
    lines = _plugin_warnings(capfd)
    assert len(lines) == 4 and len(set(lines)) == 1
    assert "wheel 'wheel' left its track (x from -1 to 1 m) at x = 1.00" in lines[0]


def _flat_scene(model: str, setup: VehicleSetup, depth_m: float = 0.145):
    """A configured scene of a short plastic run on flat ground, and the run it stands for."""
    snow = SnowCover(depth_m, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "flat", snow=snow, run_up_m=1.0, run_out_m=1.0)
    run = resolve_run(scenario, model, "wong", setup)
    vehicle_xml, scene, meshes = scenes.configured_scene(run)
    return mjcf.compile_scene(vehicle_xml, scene, meshes), run


@pytest.mark.parametrize(
    "model, setup, depth_m",
    [
        ("half-mujoco", VehicleSetup(drive="constant-speed"), 0.145),
        ("quarter-mujoco", VehicleSetup(), 0.145),  # the defaults: radial tyre, torque drive, belly
        ("quarter-mujoco", VehicleSetup("point", "normal", "torque"), 0.145),
        ("quarter-mujoco", VehicleSetup("point", "normal", "torque"), 1.2),  # the snow carries the belly
    ],
    ids=["half-radial-constant-speed", "quarter-defaults", "quarter-point-torque", "quarter-point-torque-belly"],
)
def test_on_a_plane_the_configured_plugin_is_the_bound_one_to_the_digits_of_its_config(model, setup, depth_m):
    mj_model, run = _flat_scene(model, setup, depth_m)
    reference = _reference(run)
    steps = min(len(r) for r in reference.values())
    stock, _ = stock_run(mj_model, steps)
    for name, expected in reference.items():
        peak = np.max(np.abs(expected[:steps, 0]))
        np.testing.assert_allclose(stock[name][:, 0], expected[:steps, 0], atol=1e-8 * peak, rtol=0, err_msg=name)
        np.testing.assert_allclose(stock[name][:, 1], expected[:steps, 1], atol=1e-10, rtol=0, err_msg=name)
        peak = np.max(np.abs(expected[:steps, 2]))  # the belly's drag and a buried tyre's bulldozing in it
        np.testing.assert_allclose(stock[name][:, 2], expected[:steps, 2], atol=1e-8 * peak, rtol=0, err_msg=name)


def test_reset_restarts_the_run_and_a_copy_carries_its_ruts():
    """mj_resetDataKeyframe brings back the start (the run-in rut, the controller holding the speed): the run
    repeats bit for bit; a copied mjData carries on from the same ruts as the original."""
    mj_model, _ = _flat_scene("quarter-mujoco", VehicleSetup())
    first, data = stock_run(mj_model, 400)
    start_key = mj_model.key("start").id
    mujoco.mj_resetDataKeyframe(mj_model, data, start_key)
    rut = data.plugin_state[mj_model.plugin_stateadr[0] + STATE_SIZE :]  # one wheel: the track's rut alone
    assert rut.max() > 0.05 and rut[-1] == 0.0  # the run-in behind x = 0, virgin ahead
    assert data.plugin_state[mj_model.plugin_stateadr[0] + STATE_INTEGRAL] > 0.0  # holding the speed
    again, data = stock_run(mj_model, 400)
    for name in first:
        np.testing.assert_array_equal(again[name], first[name])
    twin = copy.copy(data)
    for _ in range(200):
        mujoco.mj_step(mj_model, data)
        mujoco.mj_step(mj_model, twin)
    np.testing.assert_array_equal(twin.plugin_state, data.plugin_state)
    np.testing.assert_array_equal(twin.qpos, data.qpos)


def test_rollout_on_two_threads_steps_configured_scenes_as_mj_step_does():
    from mujoco import rollout

    mj_model, _ = _flat_scene("quarter-mujoco", VehicleSetup())
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(mj_model)
    mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("start").id)
    start = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, data, start, spec)
    steps = 300
    stepped = np.empty((steps, start.size))
    for step in range(steps):
        mujoco.mj_step(mj_model, data)
        mujoco.mj_getState(mj_model, data, stepped[step], spec)
    datas = [mujoco.MjData(mj_model) for _ in range(2)]
    rolled, _ = rollout.rollout(mj_model, datas, np.stack([start, start]), nstep=steps)
    for thread in range(2):
        np.testing.assert_array_equal(rolled[thread], stepped)


GOOD = {
    "wheels": "wheel", "tire": "point", "snow_memory": "plastic", "track_start_m": "-2", "track_end_m": "5",
    "sample_spacing_m": "0.0005", "tire_radius_m": "0.47", "tire_stiffness_n_per_m": "339000",
    "contact_area_m2": "0.13", "tire_width_m": "0.33", "snow_depth_m": "0.145", "snow_density_gcc": "0.25",
    "final_density_gcc": "0.5", "strength_pa_per_gcc": "48360", "rolling_resistance": "0.015",
    "snow_cohesion_pa": "1000", "snow_friction_deg": "20", "bare_friction": "0.8", "min_ray_incidence": "0.2",
    "trailing_coefficients": "0", "trailing_depth_scale_m": "0.22", "bulldozing_cohesive_pa": "10250",
    "bulldozing_weight_per_m": "1.88",
}  # fmt: skip


DRIVEN = {
    "drive": "torque", "target_speed_mps": "2.2", "proportional_n_per_mps": "1000", "integral_n_per_m": "100",
    "wheel_force_limit_n": "5000", "belly_body": "chassis", "belly_offset_m": "0 0 -0.4", "belly_width_m": "1.5",
    "belly_area_m2": "4.2", "belly_max_pressure_per_strength": "4",
}  # fmt: skip


def _quarter_scene(config: dict[str, str]) -> str:
    keys = "".join(f'<config key="{key}" value="{value}"/>' for key, value in config.items())
    vehicle_xml = (MODELS_DIR / "hmmwv_quarter" / "hmmwv_quarter.xml").read_text()
    body = vehicle_xml.split("<mujoco", 1)[1].split(">", 1)[1].rsplit("</mujoco>", 1)[0]
    return (
        f'<mujoco><extension><plugin plugin="snowcontact.wong"><instance name="track">{keys}</instance></plugin>'
        f'</extension>{body}<worldbody><geom name="ground" type="plane" size="0 0 1"/></worldbody></mujoco>'
    )


def test_a_good_config_compiles_and_its_wheel_sinks():
    mj_model = mujoco.MjModel.from_xml_string(_quarter_scene(GOOD))
    data = mujoco.MjData(mj_model)
    for _ in range(2000):
        mujoco.mj_step(mj_model, data)
    assert 0.02 < data.plugin_state[SINKAGE * MAX_WHEELS] < 0.0725  # below z_w = 14.5 cm x (1 - 0.25 / 0.5)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"colour": "red"}, "unrecognized attribute 'plugin:colour'"),
        ({"tire": "square"}, "config key 'tire' is 'square': expected one of: radial point"),
        ({"snow_depth_m": "-1"}, r"config key 'snow_depth_m' is '-1': expected a number in \[0, 10\]"),
        ({"snow_depth_m": "deep"}, r"config key 'snow_depth_m' is 'deep': expected a number in \[0, 10\]"),
        ({"snow_depth_m": None}, r"config key 'snow_depth_m' is missing: expected a number in \[0, 10\]"),
        ({"wheels": "tyre"}, "config key 'wheels' is 'tyre': expected the name of a body in the model"),
        ({"wheels": "wheel wheel", "trailing_coefficients": "0 0"}, "'wheels' is 'wheel wheel': expected distinct"),
        ({"final_density_gcc": "0.2"}, "config key 'final_density_gcc' is '0.2': expected a density above"),
        ({"tire": "radial", "ray_count": "45.5"}, "config key 'ray_count' is '45.5': expected a whole number"),
        ({"track_end_m": "-3"}, "config key 'track_end_m' is '-3': expected a number above track_start_m"),
        ({"snow_surface_geom": "ground", "snow_depth_m": None}, "'snow_surface_geom' is 'ground': expected the name"),
        ({"snow_surface_geom": "drift", "snow_depth_m": None}, "'snow_surface_geom' is 'drift': expected the name"),
        ({**DRIVEN, "belly_offset_m": "1 2"}, "config key 'belly_offset_m' is '1 2': expected 3 numbers, m"),
        ({**DRIVEN, "belly_area_m2": "-1"}, r"config key 'belly_area_m2' is '-1': expected a number in \[0, 100\]"),
        ({"track_end_m": "1900", "sample_spacing_m": "0.0001"}, "'sample_spacing_m' is '0.0001': expected a spacing"),
        ({**DRIVEN, "travel_joint": "rail"}, "config key 'travel_joint' is 'rail': expected the name of a joint"),
        ({"trailing_coefficients": "0 0.05"}, r"'trailing_coefficients' is '0 0.05': expected 1 number in \[0, 1\]"),
        ({"trailing_coefficients": "2"}, r"'trailing_coefficients' is '2': expected 1 number in \[0, 1\], one per"),
        ({"bulldozing_weight_per_m": None}, r"'bulldozing_weight_per_m' is missing: expected a number in \[0, 1000\]"),
        ({"snow_depth_m": " "}, r"config key 'snow_depth_m' is ' ': expected a number in \[0, 10\]"),  # not 0
        ({"track_y_m": " "}, r"config key 'track_y_m' is ' ': expected a number"),  # nor its default
        ({**DRIVEN, "integral_n_per_m": "0"}, r"'integral_n_per_m' is '0': expected a number in \[1e-06, 1e\+09\]"),
        ({"run_in_sinkage_m": "0.1"}, r"'run_in_sinkage_m' is '0.1': expected at most the snow's z_w at x = 0, 0.0725"),
        # Keys the instance's tyre, drive or snow leaves unused are checked all the same.
        ({"target_speed_mps": "-5"}, r"'target_speed_mps' is '-5': expected a number in \[0, 100\]"),
        ({"travel_joint": "rail"}, "config key 'travel_joint' is 'rail': expected the name of a joint"),
        ({"ray_law": "cubic"}, "config key 'ray_law' is 'cubic': expected one of: square-root linear"),
        ({"ray_count": "2.5"}, "config key 'ray_count' is '2.5': expected a whole number"),
        ({"snow_memory": "elastic", "trailing_coefficients": "7"}, r"'trailing_coefficients' is '7': expected 1 num"),
    ],
)
def test_a_bad_config_is_refused_at_compile_naming_the_key_its_value_and_the_valid_range(change, message):
    config = {**GOOD, **{k: v for k, v in change.items() if v is not None}}
    for key in (k for k, v in change.items() if v is None):
        del config[key]
    with pytest.raises(ValueError, match=message) as error:
        mujoco.MjModel.from_xml_string(_quarter_scene(config))
    assert "snowcontact.wong" in str(error.value).splitlines()[0]


def test_a_wheel_two_instances_name_is_refused_naming_it_and_the_other_instance():
    """A wheel in two tracks would meet the snow twice: refused in one line naming the wheel and the other track."""
    scene = _quarter_scene(GOOD)
    instance = scene.split('<extension><plugin plugin="snowcontact.wong">', 1)[1].split("</plugin>", 1)[0]
    scene = scene.replace(instance, instance + instance.replace('name="track"', 'name="other_track"'))
    with pytest.raises(
        ValueError, match="expected wheels that no other instance names \\('wheel' is a wheel of instance 'other"
    ):
        mujoco.MjModel.from_xml_string(scene)


def test_no_ground_under_the_track_is_refused_at_compile_naming_where():
    scene = _quarter_scene(GOOD).replace('<geom name="ground" type="plane" size="0 0 1"/>', "")
    with pytest.raises(ValueError, match=r"instance 'track': no colliding world geom under its track at x = -2 m"):
        mujoco.MjModel.from_xml_string(scene)


def test_import_mujoco_alone_loads_the_plugin_and_without_snowcontact_the_scene_is_refused_naming_it():
    """snowcontact registers the plugin as a ``mujoco.plugins`` entry point: ``import mujoco`` in this
    environment loads it (so ``python -m mujoco.viewer`` opens the snow scenes). Where snowcontact is not
    installed (here: its entry point hidden), MuJoCo refuses the scene in one line naming the plugin."""
    scene = MODELS_DIR / "hmmwv_half" / SNOW_BUMP_SCENE
    with_entry_point = f"import mujoco; print(mujoco.MjModel.from_xml_path({str(scene)!r}).nplugin)"
    hidden = (
        "import importlib.metadata as m; m.entry_points = lambda **kw: []\n"
        "import mujoco\n"
        f"try:\n    mujoco.MjModel.from_xml_path({str(scene)!r})\n"
        "except ValueError as error:\n    print(str(error).splitlines()[0])\n"
    )
    loaded = subprocess.run([sys.executable, "-c", with_entry_point], capture_output=True, text=True, timeout=300)
    assert loaded.returncode == 0, loaded.stderr
    assert loaded.stdout.strip() == "1"
    # The README's way in another program: snowcontact first, then MuJoCo, whose entry point finds it whole.
    path_first = f"import snowcontact; snowcontact.plugin_path(); {with_entry_point}"
    loaded = subprocess.run([sys.executable, "-c", path_first], capture_output=True, text=True, timeout=300)
    assert (loaded.returncode, loaded.stdout.strip(), loaded.stderr) == (0, "1", "")
    refused = subprocess.run([sys.executable, "-c", hidden], capture_output=True, text=True, timeout=300)
    assert refused.stdout.strip() == "XML Error: plugin snowcontact.wong not found"


def test_every_model_folder_has_its_snow_bump_scene():
    assert sorted(p.parent.name for p in MODELS_DIR.glob(f"*/{SNOW_BUMP_SCENE}")) == sorted(FOLDER_MODELS)


@pytest.mark.parametrize(
    "ground",
    [
        '<geom name="ground" type="box" size="20 2 0.5" pos="0 0 -0.4"/>',
        '<geom name="ground" type="hfield" hfield="terrain" pos="0 0 -0.4"/>',
        '<geom name="ground" type="mesh" mesh="slab" pos="0 0 0.1"/>',
    ],
    ids=["box", "hfield", "mesh"],
)
def test_the_ground_is_whatever_colliding_geom_the_scene_has(ground):
    """The plugin finds the ground by casting rays on the scene's own geoms: a wheel settling on the top of a
    box, a MuJoCo height field (a ridge whose crest, its middle row, is under the track) or a mesh 0.1 m up
    sinks as on a plane at 0.1 m, to round-off."""
    assets = (
        '<asset><hfield name="terrain" nrow="3" ncol="3" size="20 2 0.5 0.1" elevation="0 0 0 1 1 1 0 0 0"/>'
        '<mesh name="slab" vertex="-20 -2 -0.5  20 -2 -0.5  20 2 -0.5  -20 2 -0.5'
        '  -20 -2 0  20 -2 0  20 2 0  -20 2 0"/></asset>'
    )
    plane = '<geom name="ground" type="plane" size="0 0 1"/>'

    def settled_height_m(geom: str) -> float:
        scene = _quarter_scene(GOOD).replace(plane, geom).replace("<worldbody>", assets + "<worldbody>", 1)
        mj_model = mujoco.MjModel.from_xml_string(scene)
        data = mujoco.MjData(mj_model)
        for _ in range(2000):
            mujoco.mj_step(mj_model, data)
        return float(data.body("wheel").xpos[2])

    on_plane = settled_height_m(plane.replace('size="0 0 1"', 'size="0 0 1" pos="0 0 0.1"'))
    assert settled_height_m(ground) == pytest.approx(on_plane, abs=1e-9)
    assert on_plane > settled_height_m(plane) + 0.09  # it did stand 0.1 m higher


SNOW_HFIELD = (
    '<asset><hfield name="drift" nrow="3" ncol="5" size="20 2 0.29 0.1" elevation="0 0 1 1 1 0 0 1 1 1 0 0 1 1 1"/>'
    "</asset>"
)
"""A height field of snow 0.29 m deep from x = -1 m on (placed at x = -1 m: its columns at -21, -11, -1, 9, 19 m),
rising linearly from none at x = -11 m."""


def _snow_scene(snow_geom: str, config: dict[str, str]) -> str:
    scene = _quarter_scene(config).replace("<worldbody>", SNOW_HFIELD + "<worldbody>", 1)
    return scene.replace('<geom name="ground"', snow_geom + '<geom name="ground"', 1)


def _settle(scene: str) -> tuple[float, mujoco.MjModel, mujoco.MjData]:
    mj_model = mujoco.MjModel.from_xml_string(scene)
    data = mujoco.MjData(mj_model)
    for _ in range(2000):
        mujoco.mj_step(mj_model, data)
    return float(data.body("wheel").xpos[2]), mj_model, data


def test_the_snow_can_be_a_height_field_of_the_scene():
    """``snow_surface_geom`` names a geom that does not collide (here a MuJoCo height field): the snow reaches its
    top. Where it is 0.29 m above the ground the wheel settles as in ``snow_depth_m`` 0.29 everywhere; on its
    ramp each sample's z_w is that depth's (z_w = h (1 - 0.25 / 0.5)), and where it is below the ground, none."""
    without_depth = {k: v for k, v in GOOD.items() if k != "snow_depth_m"}
    geom = '<geom name="snow" type="hfield" hfield="drift" pos="-1 0 0" contype="0" conaffinity="0"/>'
    height_m, mj_model, data = _settle(_snow_scene(geom, {**without_depth, "snow_surface_geom": "snow"}))
    uniform_m, _, _ = _settle(_quarter_scene({**GOOD, "snow_depth_m": "0.29"}))
    assert height_m == pytest.approx(uniform_m, abs=1e-9)
    shallow = _settle(_quarter_scene(GOOD))[2]
    assert data.plugin_state[SINKAGE * MAX_WHEELS] > shallow.plugin_state[SINKAGE * MAX_WHEELS] + 0.01  # deeper
    binding = SwBinding.from_address(int(data.plugin_data[0]))
    x = np.ctypeslib.as_array(binding.surface_x, (binding.samples,))
    max_sinkage = np.ctypeslib.as_array(binding.max_sinkage, (binding.samples,))
    depth_m = np.clip(0.29 * (x + 11.0) / 10.0, 0.0, 0.29)
    np.testing.assert_allclose(max_sinkage, depth_m * (1 - 0.25 / 0.5), atol=1e-12)
    del mj_model


def test_a_run_in_rut_deeper_than_a_snow_geoms_z_w_is_refused_at_compile():
    """The height field's snow is 0.29 m deep at x = 0: z_w 0.145 m, and no run-in rut deeper."""
    without_depth = {k: v for k, v in GOOD.items() if k != "snow_depth_m"}
    geom = '<geom name="snow" type="hfield" hfield="drift" pos="-1 0 0" contype="0" conaffinity="0"/>'
    config = {**without_depth, "snow_surface_geom": "snow"}
    mujoco.MjModel.from_xml_string(_snow_scene(geom, {**config, "run_in_sinkage_m": "0.14"}))
    with pytest.raises(ValueError, match=r"'run_in_sinkage_m' is '0.15': expected at most the snow's z_w at x = 0"):
        mujoco.MjModel.from_xml_string(_snow_scene(geom, {**config, "run_in_sinkage_m": "0.15"}))


@pytest.mark.parametrize("final_density", ["crrel", "crrel-eq7"])
def test_a_scene_of_light_snow_whose_run_in_is_its_z_w_compiles(final_density):
    """In 0.02 g/cm^3 snow the front wheel's static sinkage is z_w itself; the scene writes both to 12 digits, and
    its run-in rut may round a few 1e-12 above the z_w the plugin computes from the other keys (it was refused)."""
    snow = SnowCover(0.145, 0.02, final_density, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "flat", snow=snow, run_up_m=1.0, run_out_m=1.0)
    vehicle_xml, scene, meshes = scenes.configured_scene(
        resolve_run(scenario, "quarter-mujoco", setup=VehicleSetup.as_in_report())
    )
    assert float(re.search(r'run_in_sinkage_m" value="([^"]+)', scene).group(1)) > 0.99 * snow.depth_m * (
        1
        - 0.02
        / snow.effective_final_density_gcc(vehicle("hmmwv").tire_width_m, vehicle("hmmwv").static_ground_pressure_pa)
    )
    mjcf.compile_scene(vehicle_xml, scene, meshes)


def _bump_scene() -> mujoco.MjModel:
    bump = '<geom name="bump" type="box" size="0.2 1 0.05" pos="0.5 0 0"/>'
    return mujoco.MjModel.from_xml_string(
        _quarter_scene(GOOD).replace('<geom name="ground"', bump + '<geom name="ground"')
    )


def _surface(data: mujoco.MjData) -> np.ndarray:
    binding = SwBinding.from_address(int(data.plugin_data[0]))
    return np.ctypeslib.as_array(binding.surface_z, (binding.samples,)).copy()


def test_a_reset_samples_the_ground_the_model_has_then_and_a_rollout_each_models_own():
    """Moving a geom of the model, then mj_resetData, gives the run on the moved ground; mujoco.rollout stepping
    one mjData with a model with the bump and one without gives each its own ground, as a loop of its own does."""
    from mujoco import rollout

    bumped, flat = _bump_scene(), _bump_scene()
    flat.geom("bump").pos[2] = -1.0  # under the plane: no bump
    data = mujoco.MjData(bumped)
    mujoco.mj_step(bumped, data)
    assert _surface(data).max() == pytest.approx(0.05 + 0.145, abs=1e-6)  # the bump's top under the snow
    bumped.geom("bump").pos[2] = -1.0
    mujoco.mj_resetData(bumped, data)
    mujoco.mj_step(bumped, data)
    assert _surface(data).max() == pytest.approx(0.145, abs=1e-12)
    bumped.geom("bump").pos[2] = 0.0
    # Reset with another model, whose run-in rut is none: its start, not the one of the model the data was made for.
    unrutted = mujoco.MjModel.from_xml_string(_quarter_scene({**GOOD, "run_in_sinkage_m": "0"}))
    rutted = mujoco.MjModel.from_xml_string(_quarter_scene({**GOOD, "run_in_sinkage_m": "0.05"}))
    reused, fresh = mujoco.MjData(rutted), mujoco.MjData(unrutted)
    assert reused.plugin_state.max() == pytest.approx(0.05)
    mujoco.mj_resetData(unrutted, reused)
    np.testing.assert_array_equal(reused.plugin_state, fresh.plugin_state)

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start = np.empty(mujoco.mj_stateSize(bumped, spec))
    mujoco.mj_resetData(bumped, data)
    data.joint("travel").qvel[0] = 2.0  # m/s: over the bump in the steps below
    mujoco.mj_getState(bumped, data, start, spec)
    steps, own = 1500, []
    for model in (bumped, flat):
        alone = mujoco.MjData(model)
        mujoco.mj_setState(model, alone, start, spec)
        states = np.empty((steps, start.size))
        for step in range(steps):
            mujoco.mj_step(model, alone)
            mujoco.mj_getState(model, alone, states[step], spec)
        own.append(states)
    assert not np.array_equal(own[0], own[1])  # the bump moved the wheel
    for models in ([bumped, flat], [flat, bumped]):
        rolled, _ = rollout.rollout(models, mujoco.MjData(bumped), np.stack([start, start]), nstep=steps)
        for index, model in enumerate(models):
            np.testing.assert_array_equal(rolled[index], own[0 if model is bumped else 1])


def test_a_snow_geom_nowhere_above_the_ground_and_two_snows_are_refused():
    without_depth = {k: v for k, v in GOOD.items() if k != "snow_depth_m"}
    buried = '<geom name="snow" type="box" size="20 2 0.1" pos="0 0 -0.5" contype="0" conaffinity="0"/>'
    with pytest.raises(ValueError, match="snow_surface_geom 'snow' is above the ground nowhere along its track"):
        mujoco.MjModel.from_xml_string(_snow_scene(buried, {**without_depth, "snow_surface_geom": "snow"}))
    with pytest.raises(ValueError, match=r"'snow_depth_m' is '0\.145': expected no depth where snow_surface_geom"):
        mujoco.MjModel.from_xml_string(_snow_scene(buried, {**GOOD, "snow_surface_geom": "snow"}))


def _terrain_scene(tmp_path, text: str, config: dict[str, str]) -> str:
    path = tmp_path / "terrain.csv"
    path.write_text(text)
    return _quarter_scene({**config, "terrain_file": str(path)})


def _samples(data: mujoco.MjData, name: str) -> np.ndarray:
    binding = SwBinding.from_address(int(data.plugin_data[0]))
    return np.ctypeslib.as_array(getattr(binding, name), (binding.samples,)).copy()


def test_a_terrain_file_is_the_ground_and_the_snow_the_scene_would_give(tmp_path):
    """``terrain_file`` (snowcontact's terrain CSV of one line) replaces the scene's geoms under the track: a file
    of the plane's level ground settles the wheel exactly as the plane does, with the snow as ``snow_depth_m``
    or as the file's own column; a rolling ground and snow are sampled as np.interp of the file (held beyond it)."""
    on_plane_m, _, plane = _settle(_quarter_scene(GOOD))
    level_m, _, level = _settle(_terrain_scene(tmp_path, "x_m,ground_m\n-10,0\n10,0\n", GOOD))
    without_depth = {k: v for k, v in GOOD.items() if k != "snow_depth_m"}
    in_file = "\ufeffx_m, ground_m, snow_depth_m\n-10,0,0.145\n\n10,0,0.145\n"  # a BOM, blanks, an empty line
    own_snow_m, _, own_snow = _settle(_terrain_scene(tmp_path, in_file, without_depth))
    assert level_m == on_plane_m and own_snow_m == on_plane_m
    np.testing.assert_array_equal(level.plugin_state, plane.plugin_state)
    np.testing.assert_array_equal(own_snow.plugin_state, plane.plugin_state)

    x_m = np.array([-1.0, 0.0, 0.3, 0.35, 1.0, 2.5])
    ground_m = np.array([0.0, 0.0, 0.12, 0.1, 0.02, 0.0])
    depth_m = np.array([0.1, 0.1, 0.05, 0.0, 0.2, 0.3])
    rows = "".join(f"{float(x)!r},{float(z)!r},{float(h)!r}\n" for x, z, h in zip(x_m, ground_m, depth_m, strict=True))
    mj_model = mujoco.MjModel.from_xml_string(
        _terrain_scene(tmp_path, "x_m,ground_m,snow_depth_m\n" + rows, without_depth)
    )
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    x = _samples(data, "surface_x")
    assert x[0] < x_m[0] and x[-1] > x_m[-1]  # the track runs past both ends of the file
    surface = np.interp(x, x_m, ground_m) + np.interp(x, x_m, depth_m)
    np.testing.assert_array_equal(_samples(data, "surface_z"), surface)
    np.testing.assert_array_equal(_samples(data, "max_sinkage"), np.interp(x, x_m, depth_m) * (1 - 0.25 / 0.5))


@pytest.mark.parametrize(
    "text, where, message",
    [
        (None, "terrain.csv", "expected a readable CSV file"),
        ("x,z\n0,0\n1,0\n", "terrain.csv", "expected a CSV whose header names x_m, ground_m"),
        ("x_m,ground_m,x_m\n0,0,0\n1,0,1\n", "terrain.csv", "expected a CSV whose header names x_m, ground_m"),
        ("x_m,ground_m\n0,0\n", "terrain.csv", "expected a CSV of at least 2 rows"),
        ("x_m,ground_m\n0,0\n1,flat\n", "terrain.csv:3", "expected a number in column ground_m"),
        ("x_m,ground_m\n0,0\n1\n", "terrain.csv:3", "expected a row of as many cells as the header"),
        ("x_m,ground_m\n0,0\n2,0\n1,0\n", "terrain.csv:4", "expected x_m increasing from row to row"),
        ("x_m,ground_m,snow_depth_m\n0,0,0.1\n1,0,-0.1\n", "terrain.csv:3", "expected a snow_depth_m from 0 to 10 m"),
        ("x_m,ground_m,snow_depth_m\n0,0,0.1\n1,0,20\n", "terrain.csv:3", "expected a snow_depth_m from 0 to 10 m"),
        # fgets' 4096 bytes: the rest of a longer line is not read as a row of its own
        ("x_m,ground_m\n-10,0" + " " * 4090 + "0.5,0.3\n10,0\n", "terrain.csv:2", "expected a line of at most 4095"),
        ("", "terrain.csv", "expected a CSV whose header names x_m, ground_m"),
    ],
)
def test_a_bad_terrain_file_is_refused_at_compile_naming_the_file_and_line(tmp_path, text, where, message):
    path = tmp_path / "terrain.csv"
    if text is not None:
        path.write_text(text)
    config = {k: v for k, v in GOOD.items() if "snow_depth_m" not in (text or "") or k != "snow_depth_m"}
    with pytest.raises(ValueError, match=message) as error:
        mujoco.MjModel.from_xml_string(_quarter_scene({**config, "terrain_file": str(path)}))
    first = str(error.value).splitlines()[0]
    assert "config key 'terrain_file' is '" in first and f"{where}'" in first


def test_a_directory_as_terrain_file_is_refused_as_unreadable(tmp_path):
    with pytest.raises(ValueError, match=r"terrain_file' is '[^']+': expected a readable CSV file \(Is a directory\)"):
        mujoco.MjModel.from_xml_string(_quarter_scene({**GOOD, "terrain_file": str(tmp_path)}))


def test_snow_both_in_a_terrain_file_and_in_the_config_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"'snow_depth_m' is '0\.145': expected none where terrain_file has"):
        mujoco.MjModel.from_xml_string(_terrain_scene(tmp_path, "x_m,ground_m,snow_depth_m\n0,0,0\n1,0,0\n", GOOD))
