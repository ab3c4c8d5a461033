"""The snow contact plugin as MuJoCo sees it: a stock MuJoCo program loads it, and its state is MuJoCo's.

The plugin keeps each run's changing values (outputs, traction command, last positions, the controller's
integral) in MuJoCo's plugin state, so ``mujoco.rollout`` steps a driven plastic run exactly as ``mj_step``
does and ``mj_resetData`` clears it; a plugin built for another MuJoCo is refused in one line.
"""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from snowcontact import RutMemory, SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.multibody.plugin import (
    MAX_WHEELS,
    OUTPUT_NAMES,
    STATE_COMMAND,
    STATE_HAS_PREVIOUS,
    STATE_INTEGRAL,
    STATE_KEPT_RUT,
    STATE_OUTPUT,
    PluginError,
    bound_contacts,
    check_build,
)
from snowcontact.multibody.prepare import prepare_run
from snowcontact.multibody.stepping import _drive_first_step, _speed_controller
from snowcontact.runs import resolve_run

SCENE = """<mujoco>
  <extension><plugin plugin="snowcontact.wong"><instance name="track"/></plugin></extension>
  <worldbody><body><joint type="slide" axis="0 0 1"/><geom size="0.1"/></body></worldbody>
</mujoco>"""


def test_a_stock_mujoco_program_needs_only_the_library():
    """Without the library MuJoCo refuses the scene, naming the plugin; with it the scene compiles and steps
    (an instance nothing bound adds no force: the body falls freely)."""
    code = f"""
import importlib.metadata
importlib.metadata.entry_points = lambda **kw: []  # as where snowcontact is not installed: no entry point
import mujoco, snowcontact
scene = '''{SCENE}'''
try:
    mujoco.MjModel.from_xml_string(scene)
except ValueError as error:
    print("refused:", "snowcontact.wong" in str(error))
mujoco.mj_loadPluginLibrary(snowcontact.plugin_path())
model = mujoco.MjModel.from_xml_string(scene)
data = mujoco.MjData(model)
for _ in range(100):
    mujoco.mj_step(model, data)
print(model.nplugin, repr(float(data.qvel[0])), repr(-9.81 * 100 * model.opt.timestep))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    refused, stepped = run.stdout.splitlines()
    assert refused == "refused: True"
    instances, speed, free_fall = stepped.split()
    assert instances == "1"
    assert float(speed) == pytest.approx(float(free_fall), rel=1e-12)


def _bump1_run(setup: VehicleSetup, model: str = "half-mujoco", memory: str = "plastic", rut=None):
    """A short crossing of bump 1 under 14.5 cm of snow, prepared."""
    snow = SnowCover(0.145, memory=memory)
    scenario = obstacle_scenario(vehicle("hmmwv"), "bump1", snow=snow, run_up_m=0.5, run_out_m=0.5)
    return prepare_run(resolve_run(scenario, model, setup=setup, rut=rut))


def test_rollout_steps_a_driven_plastic_run_as_mj_step_does():
    """The plugin's advance presses the rut and drives the wheels from its state: a native rollout from a
    state gives mj_step's states (plugin state included) and rut bit for bit."""
    from mujoco import rollout

    run = _bump1_run(VehicleSetup("point", "normal", "torque"))
    mj_model, data, contact = run.mj_model, run.data, run.contact
    controller = _speed_controller(run)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    steps = 600
    with bound_contacts(run.contacts, mj_model, data, controller=controller) as tracks:
        mujoco.mj_forward(mj_model, data)
        tracks[0].start(data)
        _drive_first_step(tracks, controller, float(data.qvel[mj_model.joint("travel").dofadr[0]]), 5e-4)
        start = np.empty(mujoco.mj_stateSize(mj_model, spec))
        mujoco.mj_getState(mj_model, data, start, spec)
        rut_before = contact.ruts.rut.sinkage_nodes_m.copy()
        met_before = [met.sinkage_nodes_m.copy() for met in contact.ruts.met_ruts]
        stepped = np.empty((steps, start.size))
        for step in range(steps):
            mujoco.mj_step(mj_model, data)
            mujoco.mj_getState(mj_model, data, stepped[step], spec)
        rut_stepped = contact.ruts.rut.sinkage_nodes_m.copy()
        contact.ruts.rut.sinkage_nodes_m[:] = rut_before
        for met, before in zip(contact.ruts.met_ruts, met_before, strict=True):
            met.sinkage_nodes_m[:] = before
        rolled, _ = rollout.rollout(mj_model, data, start[None], nstep=steps)
        np.testing.assert_array_equal(rolled[0], stepped)
        np.testing.assert_array_equal(contact.ruts.rut.sinkage_nodes_m, rut_stepped)
        assert np.max(rut_stepped - rut_before) > 0.01  # the wheels pressed a rut
        state = tracks[0].state
        assert state[STATE_HAS_PREVIOUS] == 1.0 and abs(state[STATE_INTEGRAL]) > 0.0
        plugin_at = mujoco.mj_stateSize(mj_model, int(spec) & ~int(mujoco.mjtState.mjSTATE_PLUGIN))  # its last part
        assert np.ptp(stepped[:, plugin_at + STATE_COMMAND]) > 10.0  # the driver acted
        mujoco.mj_resetData(mj_model, data)
        assert np.all(tracks[0].state == 0.0)


def test_a_plugin_built_for_another_mujoco_is_refused_in_one_line():
    running = mujoco.mj_version()
    with pytest.raises(PluginError, match=f"built for MuJoCo {running + 1000} but MuJoCo {running} runs") as error:
        check_build(running + 1000, running, 0, 0)
    assert "\n" not in str(error.value)
    with pytest.raises(PluginError, match="disagree"):
        check_build(running, running, 8, 0)


def _passive(mj_model, data, tracks, kept: bool) -> np.ndarray:
    """qfrc_passive at the data's state, the forces advance kept taken again where they hold (``kept``), or
    every wheel evaluated anew (no rut seen: NaN)."""
    saved = [track.state[STATE_KEPT_RUT : STATE_KEPT_RUT + track.wheels].copy() for track in tracks]
    if not kept:
        for track in tracks:
            track.state[STATE_KEPT_RUT : STATE_KEPT_RUT + track.wheels] = np.nan
    mujoco.mj_forward(mj_model, data)
    for track, seen in zip(tracks, saved, strict=True):
        track.state[STATE_KEPT_RUT : STATE_KEPT_RUT + track.wheels] = seen
    return data.qfrc_passive.copy()


@pytest.mark.parametrize("memory", ["elastic", "plastic"])
def test_a_first_stage_takes_advances_forces_only_at_the_state_advance_reached(memory):
    """The report's setup (point tyre, constant speed): an evaluation at the state a step reached takes the forces
    advance found there (the same to rounding as evaluating again), and one at a state set anew at that time (the
    wheels lifted 1 mm) evaluates again."""
    run = _bump1_run(VehicleSetup.as_in_report(), memory=memory)
    mj_model, data = run.mj_model, run.data
    with bound_contacts(run.contacts, mj_model, data) as tracks:
        mujoco.mj_forward(mj_model, data)
        tracks[0].start(data)
        for _ in range(400):
            mujoco.mj_step(mj_model, data)
        taken = _passive(mj_model, data, tracks, kept=True)
        np.testing.assert_allclose(taken, _passive(mj_model, data, tracks, kept=False), rtol=1e-12, atol=1e-9)
        kept_fz = tracks[0].state[STATE_OUTPUT + OUTPUT_NAMES.index("fz_n") * MAX_WHEELS]
        tracks[0].state[STATE_OUTPUT + OUTPUT_NAMES.index("fz_n") * MAX_WHEELS] = kept_fz + 1000.0
        assert np.max(np.abs(_passive(mj_model, data, tracks, kept=True) - taken)) > 500.0  # they were taken
        tracks[0].state[STATE_OUTPUT + OUTPUT_NAMES.index("fz_n") * MAX_WHEELS] = kept_fz
        data.qpos[mj_model.joint("heave").qposadr[0]] += 1e-3
        lifted = _passive(mj_model, data, tracks, kept=True)
        np.testing.assert_array_equal(lifted, _passive(mj_model, data, tracks, kept=False))
        assert np.max(np.abs(lifted - taken)) > 100.0  # the lifted wheels carry less


def test_a_first_stage_reads_the_rut_another_track_pressed_since():
    """The full car on plastic snow with one rut for both tracks, started rolled: each track's commit presses
    the rut under the other's wheels after that one kept its forces; a first stage takes them only where the rut
    under the wheel is still the one they saw (or clear below the law's sinkage), so its forces are those of
    evaluating again."""
    run = _bump1_run(VehicleSetup.as_in_report(), "full-mujoco", rut=RutMemory(-5.0, 10.0))
    mj_model, data = run.mj_model, run.data
    data.qvel[mj_model.joint("roll").dofadr[0]] = 0.2  # the tracks apart: unlike ruts under the wheels
    with bound_contacts(run.contacts, mj_model, data) as tracks:
        assert len(tracks) == 2
        mujoco.mj_forward(mj_model, data)
        for track in tracks:
            track.start(data)
        worst_n = 0.0
        for step in range(600):
            mujoco.mj_step(mj_model, data)
            if step % 20 == 19:
                taken, evaluated = (_passive(mj_model, data, tracks, kept) for kept in (True, False))
                worst_n = max(worst_n, float(np.max(np.abs(taken - evaluated))))
        assert worst_n < 1e-6
