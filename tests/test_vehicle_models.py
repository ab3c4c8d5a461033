"""The table of vehicle models (``models.MODELS``) and the one place a run is resolved (``runs.resolve_run``)."""

import ast
from pathlib import Path

import mujoco
import pytest

from snowcontact import (
    MODELS,
    ParameterError,
    RutMemory,
    SnowCover,
    VehicleSetup,
    obstacle_scenario,
    resolve_run,
    vehicle,
)
from snowcontact.multibody import mjcf
from snowcontact.multibody.prepare import prepare_run
from snowcontact.multibody.scenes import build_model

HMMWV = vehicle("hmmwv")
PACKAGE = Path(__file__).resolve().parent.parent / "snowcontact"
MUJOCO_MODELS = [name for name, model in MODELS.items() if model.multibody]


def _crossing(**options):
    return obstacle_scenario(HMMWV, "bump1", run_up_m=0.5, run_out_m=0.5, **options)


@pytest.mark.parametrize("name", MUJOCO_MODELS)
def test_each_entry_matches_its_mjcf_wheels_tracks_and_body_outputs(name):
    """What the entry says of a model is what its MJCF has: a corner per wheel, each wheel on one track,
    every joint and sensor its body outputs read."""
    model = MODELS[name]
    scenario = _crossing(snow=SnowCover(0.1))
    mj_model = build_model(scenario, name, "wong", model.default_setup())
    prefixes = mjcf.wheel_prefixes(mj_model)
    assert len(model.corners(HMMWV)) == len(prefixes)
    run = prepare_run(resolve_run(scenario, name, setup=VehicleSetup.as_in_report()))
    on_tracks = sorted(wheel for _, wheels in run.tracks for wheel in wheels)
    assert on_tracks == list(range(len(prefixes))), "every wheel on exactly one track"
    assert [side for side, _ in run.tracks] == list(model.tracks)
    for side, wheels in run.tracks:
        y = {float(mj_model.body(f"{prefixes[w]}carrier").pos[1]) for w in wheels}
        assert len(y) == 1, f"the wheels of track {side} run on one line"
    for output in model.body_outputs:
        if output.joint is not None:
            assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, output.joint) >= 0
        else:
            assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SENSOR, output.accel_sensor) >= 0
    # The corners are the wheels', in the MJCF's order: each wheel's unsprung mass is its corner's.
    for prefix, corner in zip(prefixes, model.corners(HMMWV), strict=True):
        wheel_kg = mj_model.body_subtreemass[mj_model.body(f"{prefix}carrier").id]
        assert wheel_kg == pytest.approx(corner.unsprung_mass_kg, rel=1e-9)


def test_a_missing_setup_is_the_models_default_everywhere():
    """One meaning of ``setup=None``: the model's default for the ground contact, whichever entry is called."""
    bare = _crossing(profile="point")
    for name, model in MODELS.items():
        assert resolve_run(bare, name).setup == model.default_setup("wong")
        if model.multibody:
            assert resolve_run(bare, name).setup == VehicleSetup()
            assert resolve_run(bare, name, "native").setup == VehicleSetup.as_in_report()
    assert resolve_run(bare, "quarter").setup == VehicleSetup.as_in_report()


def test_resolving_makes_the_run_the_tyre_meets_and_refuses_what_the_model_cannot_run():
    crossing = _crossing(snow=SnowCover(0.145))
    assert crossing.profile == "envelope"
    assert resolve_run(crossing, "half-mujoco").scenario.profile == "point"  # the radial tyre's rays
    point = VehicleSetup("point", "normal", "torque")
    assert resolve_run(crossing, "half-mujoco", setup=point).scenario.profile == "envelope"
    assert resolve_run(crossing, "quarter").scenario.outputs == "held"  # the analytic model holds its runs
    refusals = [
        (dict(model="quarter", setup=VehicleSetup()), "tire_model"),
        (dict(model="quarter", ground_contact="native"), "ground_contact"),
        (dict(model="half-mujoco", ground_contact="native"), "ground_contact"),  # snow under native contact
        (dict(model="tractor"), "model"),
        (dict(model="half-mujoco", backend="gpu"), "backend"),
        (dict(model="half-mujoco", frame_interval_s=0.1), "frame_interval_s"),  # frames need a field
        (dict(model="quarter", rut=[RutMemory(-1.0, 5.0)]), "rut"),  # one rut, not a list of them
        (dict(model="full-mujoco", rut=[RutMemory(-5.0, 5.0)] * 3), "rut"),  # one per track: two
        (dict(model="quarter", lateral_offset_m=0.5), "lateral_offset_m"),  # no field to be offset on
    ]
    for options, name in refusals:
        with pytest.raises(ParameterError) as error:
            resolve_run(crossing, **options)
        assert error.value.name == name, options
    one_sided = _crossing(obstacle_side="left")
    assert resolve_run(one_sided, "full-mujoco").scenario.obstacle_side == "left"  # two tracks: it can
    for name in ("quarter", "quarter-mujoco", "half-mujoco"):
        with pytest.raises(ParameterError, match="both for models other than full-mujoco"):
            resolve_run(one_sided, name)


def _model_name_comparisons(path: Path) -> list[str]:
    """Where a module compares something with a model's name (``== "quarter"``, ``in ("half-mujoco", ...)``)."""
    names = set(MODELS)
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Compare):
            continue
        for operand in (node.left, *node.comparators):
            constants = operand.elts if isinstance(operand, ast.Tuple | ast.List | ast.Set) else [operand]
            if any(isinstance(c, ast.Constant) and c.value in names for c in constants):
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    return found


def test_no_module_but_the_table_switches_on_a_models_name():
    """A new vehicle is one entry of ``MODELS``: the rest of the package asks the entry, never the name."""
    switches = [
        where
        for path in sorted(PACKAGE.rglob("*.py"))
        if path.name != "models.py"
        for where in _model_name_comparisons(path)
    ]
    assert not switches, switches
