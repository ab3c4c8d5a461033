"""The generated MJCF models under models/: fresh, loadable, named, calibrated."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from snowcontact import vehicle
from snowcontact.mjcf import MODELS_DIR, generated_files, static_deflections_m
from snowcontact.params import HalfCar

SCENES = sorted(MODELS_DIR.glob("*/scene*.xml"))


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


def test_every_model_folder_has_readme_and_changelog():
    for folder in ("hmmwv_quarter", "hmmwv_half"):
        assert (MODELS_DIR / folder / "README.md").is_file()
        assert (MODELS_DIR / folder / "CHANGELOG.md").is_file()
        assert (MODELS_DIR / folder / f"{folder}.xml").is_file()


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_compiles_steps_2s_without_warnings_and_names_everything(scene: Path):
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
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
