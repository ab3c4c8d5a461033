"""Compiled MuJoCo scenes of a run, kept per process.

Compiling the MJCF is most of a short run's set-up, and a sweep meets the same few vehicles, bumps and snow
depths again and again: ``build_model`` keeps each compiled scene (``_compiled_model``, keyed by everything it
reads of a run: model, corner, bump, snow depth, dt, ground contact, drive, cab mounts) and gives each run its
own copy (``mj_copyModel``, the same numbers), so a run may change its model's options without touching later
runs. ``warm_up`` does before forking workers what their first run would do.
"""

from __future__ import annotations

import copy
import functools

import mujoco

from snowcontact.models import MODELS, model_named
from snowcontact.multibody import calibration, mjcf
from snowcontact.multibody.plugin import load_plugin
from snowcontact.scenario import Scenario
from snowcontact.snow import SnowCover
from snowcontact.terrain import CircularBump, bump_mesh
from snowcontact.tire import VehicleSetup
from snowcontact.vehicles import VehicleCorner

MODEL_CACHE_SIZE = 128
"""Compiled models a process keeps (about 0.3 MB each): every bump and snow depth of a 10,000-crossing sweep."""


@functools.lru_cache(maxsize=8)
def native_solref(model: str, corner: VehicleCorner) -> str:
    """The solref that makes native contact this model's tyre spring (``calibration.native_solref``), once per
    process."""
    vehicle_xml = MODELS[model].vehicle_xml
    return calibration.native_solref(lambda solref: vehicle_xml(corner, solref, driven=False, cab_mounts=True), corner)


@functools.lru_cache(maxsize=32)
def _bump_stl(bump: CircularBump) -> bytes:
    return mjcf.mesh_bytes(bump_mesh(bump))


@functools.lru_cache(maxsize=MODEL_CACHE_SIZE)
def _compiled_model(
    model: str,
    corner: VehicleCorner,
    bump: CircularBump | None,
    snow_depth_m: float,
    dt_s: float,
    ground_contact: str,
    driven: bool,
    cab_mounts: bool,
) -> mujoco.MjModel:
    """The compiled scene of these inputs, which are all that ``build_model`` reads of a scenario and setup."""
    vehicle = MODELS[model].vehicle_xml(corner, native_solref(model, corner), driven=driven, cab_mounts=cab_mounts)
    meshes = {"bump.stl": _bump_stl(bump)} if bump is not None else {}
    tracks = 0
    if ground_contact == "wong":  # the snow contact plugin's instances, one per wheel track
        load_plugin()
        tracks = len(MODELS[model].tracks)
    scene = mjcf.scene_xml("vehicle.xml", bump, "bump.stl" if bump else None, snow_depth_m, snow_contact_tracks=tracks)
    mj_model = mjcf.compile_scene(vehicle, scene, meshes)
    mj_model.opt.timestep = dt_s
    if ground_contact == "wong":
        mj_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return mj_model


def shared_model(scenario: Scenario, model: str, ground_contact: str, setup: VehicleSetup) -> mujoco.MjModel:
    """The process's compiled model of this run: only to read (``build_model`` gives a copy to run)."""
    bump = scenario.ground if isinstance(scenario.ground, CircularBump) else None
    corner, depth_m, dt_s = scenario.corner, scenario.snow.depth_m, scenario.dt_s
    driven = setup.drive == "torque"
    return _compiled_model(model, corner, bump, depth_m, dt_s, ground_contact, driven, setup.cab_mounts)


def build_model(scenario: Scenario, model: str, ground_contact: str, setup: VehicleSetup) -> mujoco.MjModel:
    """The compiled vehicle of ``model`` for this scenario's corner, on its ground: the run's own copy."""
    return copy.copy(shared_model(scenario, model, ground_contact, setup))


def warm_up(model: str, corner: VehicleCorner) -> None:
    """Do now what the first run of this vehicle in this process would do first (load the snow contact plugin,
    compile its scene, solve its solref), with a short run on plastic snow. Processes forked afterwards inherit
    them."""
    from snowcontact.runs import simulate
    from snowcontact.scenario import obstacle_scenario

    if not model_named(model).multibody:
        return
    reach_m = corner.tire_radius_m
    snow = SnowCover(0.05, memory="plastic")
    short = obstacle_scenario(corner, "flat", run_up_m=reach_m, run_out_m=reach_m, snow=snow)
    simulate(short, model, setup=VehicleSetup.as_in_report())


def configured_scene_xml(run, vehicle_file: str, bump_mesh_file: str) -> str:
    """A resolved run (``runs.resolve_run``: uniform snow, its vehicle, its bump or flat ground) as a scene that
    binds the snow contact plugin itself (``plugin.scene_config``), for any MuJoCo program: it includes
    ``vehicle_file``, meshes its bump from ``bump_mesh_file`` and starts from the keyframe ``start``, the run's
    initial state."""
    from snowcontact.multibody.plugin import scene_config
    from snowcontact.multibody.prepare import prepare_run
    from snowcontact.multibody.stepping import _speed_controller

    prepared = prepare_run(run)
    controller = _speed_controller(prepared) if run.setup.drive == "torque" else None
    configs = [scene_config(contact, prepared.mj_model, controller) for contact in prepared.contacts]
    ground = run.scenario.ground
    bump = ground if isinstance(ground, CircularBump) else None
    data = prepared.data
    return mjcf.scene_xml(
        vehicle_file,
        bump,
        bump_mesh_file if bump else None,
        run.scenario.snow.depth_m,
        snow_contact_configs=configs,
        start_key=("start", data.qpos, data.qvel),
    )


def configured_scene(run) -> tuple[str, str, dict[str, bytes]]:
    """``configured_scene_xml`` of a run with its vehicle XML and meshes, as ``mjcf.compile_scene`` takes them."""
    scenario, model = run.scenario, run.model.name
    bump = scenario.ground if isinstance(scenario.ground, CircularBump) else None
    driven = run.setup.drive == "torque"
    vehicle = MODELS[model].vehicle_xml(
        scenario.corner, native_solref(model, scenario.corner), driven=driven, cab_mounts=run.setup.cab_mounts
    )
    scene = configured_scene_xml(run, "vehicle.xml", "bump.stl")
    return vehicle, scene, {"bump.stl": _bump_stl(bump)} if bump else {}
