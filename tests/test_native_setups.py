"""The snow contact plugin (``multibody.plugin``) against the Python reference for every vehicle setup.

The native ``mjcb_passive`` must apply what ``WongContact.evaluate`` and
``WongContact.callback`` apply: the radial tyre's rays, the point tyre's force
along the surface normal, and with torque drive the clipped traction and the
rolling and compaction resistance along the track. Two levels: the generalised
forces of single states (every branch, to round-off), and whole runs (the
recorded normal force, sinkage and longitudinal force of both backends agree to
1e-12 of their range, and the plastic runs leave the same rut).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from snowcontact import RutMemory, SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.multibody.contact import WongContact, passive_callback
from snowcontact.multibody.plugin import bound_contacts
from snowcontact.multibody.prepare import prepare_run
from snowcontact.runs import resolve_run, simulate
from snowcontact.tire import rolling_resistance_n

HMMWV = vehicle("hmmwv")
SETUPS = {
    "radial-normal-torque": VehicleSetup("radial", "normal", "torque"),
    "radial-linear-rays-torque": VehicleSetup("radial", "normal", "torque", ray_law="linear"),
    "point-normal-constant-speed": VehicleSetup("point", "normal", "constant-speed"),
    "point-normal-torque": VehicleSetup("point", "normal", "torque"),
    "report": VehicleSetup.as_in_report(),  # point tyre, vertical force, constant speed
}
SNOWS = {
    "bare-plastic": SnowCover(0.0, memory="plastic"),
    "bare-elastic": SnowCover(0.0, memory="elastic"),
    "snow-plastic": SnowCover(0.145, memory="plastic"),
    "snow-elastic": SnowCover(0.145, memory="elastic"),
    "deep-plastic": SnowCover(0.6, memory="plastic"),  # a driven body's belly drags in it
}
EVERY_SETUP = [
    VehicleSetup(tire_model, contact_force, drive)
    for tire_model in ("radial", "point")
    for contact_force in (("normal",) if tire_model == "radial" else ("normal", "vertical"))
    for drive in ("torque", "constant-speed")
] + [VehicleSetup("radial", "normal", "torque", ray_count=count) for count in (1, 31, 200)]
"""The radial tyre sets its rays' directions itself: its ``contact_force`` is always ``normal``. A one-ray
radial tyre is the point tyre; 31 rays sum in one of numpy's blocks of 8-wide running sums, 200 in two blocks."""
MODELS = ("quarter-mujoco", "half-mujoco")
TOLERANCE = 1e-12
"""Relative agreement required of the compiled contact: round-off (the half-car's pitch hinge Jacobian is
computed by another formula than MuJoCo's, and C-library log/atan/tan may differ from numpy's in the last bit)."""


def setup_id(setup: VehicleSetup) -> str:
    return f"{setup.tire_model}-{setup.contact_force}-{setup.drive}-{setup.ray_count}"


def _scenario(snow: SnowCover, speed_kmh: float | None = None):
    return obstacle_scenario(HMMWV, "bump1", speed_kmh, snow=snow, profile="point", run_up_m=1.0, run_out_m=1.0)


HALF_CAR_RUN_SPEED_KMH = 16.0
"""The half car's whole runs cross bump 1 at twice its test speed: half the steps of the Python reference (its radial
tyre's run took 90 s at 8 km/h), and the rear wheel leaves the ground, a branch of its own."""


def _close(python: np.ndarray, compiled: np.ndarray, floor: float) -> float:
    """Largest difference over the reference's range (at least ``floor``)."""
    return float(np.max(np.abs(compiled - python)) / max(float(np.max(np.abs(python))), floor))


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("setup", EVERY_SETUP, ids=setup_id)
@pytest.mark.parametrize("snow_name", ["bare-plastic", "snow-plastic", "snow-elastic", "deep-plastic"])
def test_compiled_generalised_forces_are_the_python_callbacks(model, setup, snow_name):
    """At many states (on and off the bump, sunk and lifted, old ruts, any traction asked) both callbacks
    give the same qfrc_passive: the same forces at the wheel centres through the same joint chains."""
    snow = SNOWS[snow_name]
    run = prepare_run(resolve_run(_scenario(snow), model, "wong", setup))
    mj_model, data, contact = run.mj_model, run.data, run.contact
    if contact.ruts.rut is not None:
        for rut in (contact.ruts.rut, *contact.ruts.met_ruts):  # an old rut the wheels meet: some of them press deeper
            rut.commit(-3.0, 1.5, 0.005, 0.06)
    rng = np.random.default_rng(7)
    start = data.qpos.copy()
    travel, heave = mj_model.joint("travel").qposadr[0], mj_model.joint("heave").qposadr[0]
    pairs, compacting = [], 0
    for _ in range(150):
        data.qpos[:] = start
        data.qpos[travel] += rng.uniform(-1.0, 3.0)
        data.qpos[heave] += rng.uniform(-0.08, 0.04)
        if model == "half-mujoco":
            data.qpos[mj_model.joint("pitch").qposadr[0]] += rng.uniform(-0.02, 0.02)
        contact.traction_command_n[:] = rng.uniform(-20e3, 20e3, contact.traction_command_n.size)
        qfrc = []
        contact.stage_base = None  # both evaluate in full, as a fresh binding does
        for compiled in (True, False):
            compiled_contact = bound_contacts([contact], mj_model, data, commits=False)
            with compiled_contact if compiled else passive_callback(contact.callback):
                mujoco.mj_forward(mj_model, data)
            qfrc.append(data.qfrc_passive.copy())
        pairs.append(qfrc)
        forces = contact.evaluate(*contact.wheel_positions(data))
        compacting += int(np.any(forces.motion_resistance_n > rolling_resistance_n(forces.normal_force_n) + 1.0))
    compiled, python = np.array(pairs).transpose(1, 0, 2)
    assert np.max(np.abs(python)) > 1e3  # the wheels were loaded
    scale = np.max(np.abs(python), axis=0) + 1e-9  # each dof's range over the states
    assert np.all(np.abs(compiled - python) <= TOLERANCE * scale)
    if setup.drive == "torque":  # the travel joint carries the wheels' longitudinal forces
        assert np.max(np.abs(python[:, mj_model.joint("travel").dofadr[0]])) > 1e3
    if setup.tire_model == "point" and snow.depth_m > 0 and snow.memory == "plastic":
        assert compacting > 0  # the states exercised Bekker's compaction resistance below the old rut


RUN_CASES = [
    pytest.param(
        model,
        setup_name,
        snow_name,
        id=f"{snow_name}-{setup_name}-{model}",
        # CI runs every setup on the quarter-car and the half-car on plastic snow; -m slow runs the rest.
        marks=() if model == "quarter-mujoco" or snow_name == "snow-plastic" else pytest.mark.slow,
    )
    for snow_name in ("bare-plastic", "bare-elastic", "snow-plastic", "snow-elastic")
    for setup_name in SETUPS
    for model in MODELS
]


@pytest.mark.parametrize(("model", "setup_name", "snow_name"), RUN_CASES)
def test_compiled_run_gives_the_python_run(model, setup_name, snow_name, monkeypatch):
    setup, snow = SETUPS[setup_name], SNOWS[snow_name]
    scenario = _scenario(snow, HALF_CAR_RUN_SPEED_KMH if model == "half-mujoco" else None)
    ruts = {backend: RutMemory(-5.0, 10.0) if snow.memory == "plastic" else None for backend in ("python", "compiled")}
    python = simulate(scenario, model, rut=ruts["python"], backend="python", setup=setup)

    def refuse(self, model, data):
        raise AssertionError("the compiled run called the Python callback")

    monkeypatch.setattr(WongContact, "callback", refuse)
    compiled = simulate(scenario, model, rut=ruts["compiled"], backend="compiled", setup=setup)
    np.testing.assert_array_equal(compiled.time_s, python.time_s)
    for wheel in python.wheels:
        reference, native = python.wheels[wheel], compiled.wheels[wheel]
        assert np.max(reference["normal_force_n"]) > 0.5 * HMMWV.static_load_n  # it stood on its wheels
        assert _close(reference["normal_force_n"], native["normal_force_n"], 1.0) <= TOLERANCE
        assert _close(reference["sinkage_m"], native["sinkage_m"], 1e-6) <= TOLERANCE
        assert _close(reference["longitudinal_force_n"], native["longitudinal_force_n"], 1.0) <= TOLERANCE
        assert _close(reference["wheel_z_m"], native["wheel_z_m"], 1e-3) <= TOLERANCE
        # The ground pushes back along the track: up the bump's face (normal force) and against the drive; the
        # report's vertical force at constant speed not at all.
        if setup.is_report:
            assert np.all(reference["longitudinal_force_n"] == 0.0) and np.all(native["longitudinal_force_n"] == 0.0)
        else:
            assert np.max(np.abs(reference["longitudinal_force_n"])) > 100.0
        if snow.depth_m > 0:
            assert np.max(reference["sinkage_m"]) > 0.01
        else:
            assert np.all(reference["sinkage_m"] == 0.0) and np.all(native["sinkage_m"] == 0.0)
    assert _close(python.body["speed_mps"], compiled.body["speed_mps"], 1.0) <= TOLERANCE
    if snow.memory == "plastic":
        np.testing.assert_allclose(ruts["compiled"].sinkage_nodes_m, ruts["python"].sinkage_nodes_m, rtol=0, atol=1e-14)
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize(
    "setup", [VehicleSetup.as_in_report(), VehicleSetup(drive="constant-speed")], ids=["report", "radial"]
)
def test_a_run_that_goes_unstable_stops_at_the_same_step_and_time_on_both_backends(setup, tmp_path, monkeypatch):
    """A ground 10^9 km high ahead of x = 0.5 m throws the wheels off: MuJoCo warns of a huge velocity. The compiled
    loop, which rolls steps out in chunks, goes back and steps the chunk one at a time to name the step, as
    the reference does, and both give the time that step reached (not the reset state's)."""
    from snowcontact.errors import SimulationDiverged
    from snowcontact.multibody.stepping import _step_blocks

    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT in the working directory
    snow = SnowCover(0.145, memory="plastic")
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=1.0, run_out_m=1.0)
    errors = []
    for backend in ("compiled", "python"):
        run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", setup))
        window = run.contact.window
        window.virgin_surface_m[window.surface_x_m > 0.5] = 1e12
        with pytest.raises(SimulationDiverged, match="MuJoCo warning mjWARN_BAD") as error:
            for _ in _step_blocks(run, "wong", backend):
                pass
        errors.append(str(error.value))
    assert errors[0] == errors[1]
    step = int(errors[0].split("(step ")[1].split(")")[0])
    time_s = float(errors[0].split("at t = ")[1].split(" s")[0])
    assert time_s == pytest.approx((step + 1) * scenario.dt_s, abs=1e-4)
