"""The generated MJCF models under models/: fresh, Menagerie-laid-out, loadable, named, at rest at home, calibrated."""

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from snowcontact import vehicle
from snowcontact.multibody.calibration import HOME_QACC_TOLERANCE, home_keyframe_qpos, static_deflections_m
from snowcontact.multibody.mjcf import wheel_prefixes
from snowcontact.multibody.publish import MODELS_DIR, SNOW_BUMP_SCENE, generated_files
from snowcontact.vehicles import FullCar, HalfCar

SCENES = sorted(MODELS_DIR.glob("*/scene*.xml"))
NATIVE_SCENES = [scene for scene in SCENES if scene.name != SNOW_BUMP_SCENE]
"""The scenes on MuJoCo's own contact (the snow bump scene's ground force is the snow contact plugin's)."""
MODEL_FOLDERS = sorted(p for p in MODELS_DIR.iterdir() if p.is_dir())


def test_committed_models_equal_a_fresh_generation():
    fresh = generated_files()
    committed = {
        str(p.relative_to(MODELS_DIR)): p.read_bytes()
        for p in MODELS_DIR.rglob("*")
        if p.is_file() and p.name != "CHANGELOG.md"
    }
    assert sorted(committed) == sorted(fresh)
    stale = [name for name in fresh if fresh[name] != committed[name]]
    assert not stale, f"run `snowcontact generate-models`: stale {stale}"


@pytest.mark.parametrize("folder", MODEL_FOLDERS, ids=lambda p: p.name)
def test_home_keyframe_does_not_depend_on_the_round_off_of_its_solve(folder: Path):
    """Another machine's linear algebra rounds the Newton solve differently (the committed keyframes differed
    in their tenth digit between two machines); a different finite-difference step rounds it differently
    here, and must write the same keyframe."""
    vehicle_xml = (folder / f"{folder.name}.xml").read_text()
    committed = mujoco.MjModel.from_xml_string(vehicle_xml).key("home").qpos
    for step_m in (3e-8, 1e-7, 3e-7):
        np.testing.assert_array_equal(home_keyframe_qpos(vehicle_xml, step_m=step_m), committed)
    assert np.count_nonzero(committed) > 1  # not rounded away: the heave, at least, is resolved


@pytest.mark.parametrize("folder", MODEL_FOLDERS, ids=lambda p: p.name)
def test_home_keyframe_is_within_its_tolerance_and_writes_round_off_as_zero(folder: Path):
    model = mujoco.MjModel.from_xml_path(str(folder / "scene.xml"))  # on flat bare ground
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    assert np.max(np.abs(data.qacc)) < HOME_QACC_TOLERANCE
    if folder.name == "hmmwv_full":  # a symmetric vehicle: its roll at rest is round-off
        for joint in ("roll", "cab_roll"):
            assert model.key("home").qpos[model.joint(joint).qposadr[0]] == 0.0


@pytest.mark.parametrize("folder", MODEL_FOLDERS, ids=lambda p: p.name)
def test_model_folder_has_the_menagerie_layout(folder: Path):
    """Loading and stepping every scene is the scene test's job; this one checks the folder around them."""
    vehicle = f"{folder.name}.xml"
    for required in (vehicle, "scene.xml", "README.md", "LICENSE", "CHANGELOG.md"):
        assert (folder / required).is_file(), f"{folder.name} lacks {required}"
    assert (folder / "assets").is_dir()
    roots = {xml.name: ET.parse(xml).getroot() for xml in folder.glob("*.xml")}
    referenced = {element.get("file") for root in roots.values() for element in root.iter() if element.tag != "include"}
    assets = {p.relative_to(folder / "assets").as_posix() for p in (folder / "assets").rglob("*") if p.is_file()}
    assert assets, f"{folder.name}/assets is empty"
    assert not assets - referenced, f"unreferenced assets in {folder.name}: {sorted(assets - referenced)}"
    scenes = sorted(name for name in roots if name.startswith("scene"))
    assert "scene.xml" in scenes
    for scene in scenes:
        assert [i.get("file") for i in roots[scene].iter("include")] == [vehicle], f"{scene} does not include {vehicle}"
    assert "Requires MuJoCo 4.0 or later" in (folder / "README.md").read_text()
    assert roots[vehicle].find("keyframe/key[@name='home']") is not None
    model = mujoco.MjModel.from_xml_path(str(folder / vehicle))
    assert model.key("home").qpos.size == model.nq


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_compiles_steps_2s_without_warnings_and_names_everything(scene: Path):
    model = mujoco.MjModel.from_xml_path(str(scene))  # snowcontact's entry point has loaded its plugin
    data = mujoco.MjData(model)
    if scene.name == SNOW_BUMP_SCENE:
        mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    for _ in range(int(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos))
    for kind, count in (("body", model.nbody), ("joint", model.njnt), ("geom", model.ngeom), ("site", model.nsite)):
        for index in range(1 if kind == "body" else 0, count):
            assert getattr(model, kind)(index).name, f"unnamed {kind} {index} in {scene}"
    if "bump" in scene.name:
        assert model.geom("bump").type == mujoco.mjtGeom.mjGEOM_MESH
    assert model.geom("ground").type == mujoco.mjtGeom.mjGEOM_PLANE


def test_native_tire_deflection_matches_the_tire_spring_within_2_percent():
    corner = vehicle("hmmwv")
    half = HalfCar.from_front_corner(corner)
    quarter_xml = (MODELS_DIR / "hmmwv_quarter" / "hmmwv_quarter.xml").read_text()
    half_xml = (MODELS_DIR / "hmmwv_half" / "hmmwv_half.xml").read_text()
    (quarter,) = static_deflections_m(quarter_xml)
    front, rear = static_deflections_m(half_xml)
    assert quarter == pytest.approx(corner.static_tire_deflection_m, rel=0.02)
    assert front == pytest.approx(half.front.static_tire_deflection_m, rel=0.02)
    assert rear == pytest.approx(half.rear.static_tire_deflection_m, rel=0.02)
    full = FullCar.from_half_car(half)
    full_xml = (MODELS_DIR / "hmmwv_full" / "hmmwv_full.xml").read_text()
    for deflection, wheel in zip(static_deflections_m(full_xml), full.corners, strict=True):
        assert deflection == pytest.approx(wheel.static_tire_deflection_m, rel=0.02)


@pytest.mark.parametrize("scene", NATIVE_SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_home_keyframe_is_the_static_equilibrium_under_native_contact(scene: Path):
    model = mujoco.MjModel.from_xml_path(str(scene))
    bodies = ["chassis", *(f"{p}wheel" for p in wheel_prefixes(model))]
    home = model.key("home")
    assert not np.any(home.qvel), "home is at rest"
    # Warm-started, the solver can accept qacc = 0 a little off equilibrium and hold that state still
    # (the quarter-car's qpos0 does not move), so the check runs without warmstart too.
    shipped = model.opt.disableflags
    for disabled in (0, mujoco.mjtDisableBit.mjDSBL_WARMSTART):
        model.opt.disableflags = shipped | disabled
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, home.id)
        mujoco.mj_forward(model, data)
        assert data.ncon == len(bodies) - 1, "each tyre, and only the tyres, on the ground"
        np.testing.assert_allclose(data.qacc, 0.0, atol=1e-6)
        start = np.array([data.body(b).xpos[2] for b in bodies])
        for _ in range(round(1.0 / model.opt.timestep)):
            mujoco.mj_step(model, data)
        heights = np.array([data.body(b).xpos[2] for b in bodies])
        np.testing.assert_allclose(heights, start, rtol=0, atol=1e-4)
