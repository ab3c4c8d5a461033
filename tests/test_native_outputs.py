"""The snow contact plugin's recorded outputs and rut presses against the Python reference.

With the compiled backend each step's outputs (``WheelForces``) come from the plugin (``snowcontact/plugin``),
which records them at the state each step reaches, not from ``WongContact.evaluate``, and the plugin presses
the ruts. Four levels: its Wright omega against scipy's, the recorded values at single states against
``evaluate`` (every setup), its rut presses against ``RutMemory``'s numpy (node for node), and whole runs
(outputs, sensors, where a stuck run stops and the rut left behind against the Python step loop's).
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest

from snowcontact import RutMemory, SnowCover, VehicleSetup, obstacle_scenario, vehicle
from snowcontact.models import BACKENDS
from snowcontact.multibody.contact import WongContact
from snowcontact.multibody.plugin import OUTPUT_NAMES, STATE_COMMAND, bound_contacts, load_plugin
from snowcontact.multibody.prepare import prepare_run
from snowcontact.params import ROLLING_RESISTANCE_COEFFICIENT
from snowcontact.runs import resolve_run, simulate
from tests.test_native_setups import EVERY_SETUP, MODELS, TOLERANCE, setup_id

HMMWV = vehicle("hmmwv")
SNOWS = {
    "bare-plastic": SnowCover(0.0, memory="plastic"),
    "snow-plastic": SnowCover(0.145, memory="plastic"),
    "snow-elastic": SnowCover(0.145, memory="elastic"),
    "deep-plastic": SnowCover(1.0, memory="plastic"),  # the belly drags, a tyre buried past its centre bulldozes
}
REPORT = VehicleSetup.as_in_report()


def _scenario(snow: SnowCover, run_out_m: float = 1.0):
    return obstacle_scenario(HMMWV, "bump1", snow=snow, profile="point", run_up_m=1.0, run_out_m=run_out_m)


def _close(reference: np.ndarray, value: np.ndarray, floor: float) -> float:
    """Largest difference over the reference's range (at least ``floor``); NaN where both are NaN counts 0."""
    both_nan = np.isnan(reference) & np.isnan(value)
    difference = np.where(both_nan, 0.0, np.abs(value - reference))
    scale = max(float(np.nanmax(np.abs(reference), initial=0.0)), floor)
    return float(np.max(difference, initial=0.0) / scale)


def test_recorded_outputs_over_a_snow_fields_strips_are_evaluates():
    """On a snow field whose strips under the track lie at their own levels, some pressed deeper than the
    track's z_w (as an earlier pass over deeper snow beside it leaves them), the square-root rays' columns over
    the strips give what ``evaluate`` gives, state by state."""
    from snowcontact import SnowField

    scenario = obstacle_scenario(HMMWV, "flat", 6.0, snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5)
    field = SnowField(scenario, -5.0, 11.0, half_width_m=1.2)
    nodes = np.arange(field.x_m.size)
    deep = (field.x_m > 1.0) & (field.x_m < 2.5)  # every strip 8.5 cm down: z_w holds the columns there
    for row, strip in enumerate(field.strips):  # elsewhere up to 9 cm, z_w 7.25 cm; every third strip virgin
        strip.sinkage_nodes_m[:] = np.where(deep, 0.085, 0.09 * np.sin(0.002 * nodes + 0.9 * row) ** 2 * (row % 3 != 0))
    run = prepare_run(resolve_run(scenario, "half-mujoco", "wong", VehicleSetup(), field=field))
    mj_model, data, contact = run.mj_model, run.data, run.contact
    rng = np.random.default_rng(5)
    start = data.qpos.copy()
    travel, heave = mj_model.joint("travel").qposadr[0], mj_model.joint("heave").qposadr[0]
    names = ("fz_n", "fx_n", "sinkage_m", "column_sinkage_m")
    recorded, evaluated = {name: [] for name in names}, {name: [] for name in names}
    with bound_contacts([contact], mj_model, data, commits=False) as (recorder,):
        for _ in range(60):
            data.qpos[:] = start
            data.qpos[travel] += rng.uniform(0.0, 4.0)
            data.qpos[heave] += rng.uniform(-0.06, 0.02)
            values = dict(
                zip([*OUTPUT_NAMES, "column_x_m", "column_sinkage_m"], recorder.record(mj_model, data), strict=True)
            )
            forces = contact.evaluate(*contact.wheel_positions(data), contact.belly_point(data))
            for name in names:
                recorded[name].append(values[name])
                evaluated[name].append(getattr(forces, name))
    for name in names:
        reference, native = np.array(evaluated[name]), np.array(recorded[name])
        if name == "column_sinkage_m":
            np.testing.assert_array_equal(np.isnan(native), np.isnan(reference))
            assert np.nanmax(reference) > 0.0725 - 1e-9  # some columns stand at z_w on strips pressed below it
        assert _close(reference, native, 1e-6 if "sinkage" in name else 1.0) <= TOLERANCE, name


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("setup", EVERY_SETUP, ids=setup_id)
@pytest.mark.parametrize("snow_name", list(SNOWS))
def test_recorded_outputs_are_evaluates(model, setup, snow_name):
    """At many states the plugin's law writes what ``evaluate`` returns."""
    snow = SNOWS[snow_name]
    run = prepare_run(resolve_run(_scenario(snow), model, "wong", setup))
    mj_model, data, contact = run.mj_model, run.data, run.contact
    if contact.ruts.rut is not None:
        for rut in (contact.ruts.rut, *contact.ruts.met_ruts):  # an old rut the wheels meet: some of them press deeper
            rut.commit(-3.0, 1.5, 0.005, 0.06)
        contact.ruts.met_ruts[0].sinkage_nodes_m[:] *= 0.5  # the wheels meet ruts of their own
    rng = np.random.default_rng(11)
    start = data.qpos.copy()
    travel, heave = mj_model.joint("travel").qposadr[0], mj_model.joint("heave").qposadr[0]
    names = [*OUTPUT_NAMES, "column_x_m", "column_sinkage_m"]
    recorded, evaluated = {name: [] for name in names}, {name: [] for name in names}
    with bound_contacts([contact], mj_model, data, commits=False) as (recorder,):
        for _ in range(100):
            data.qpos[:] = start
            data.qpos[travel] += rng.uniform(-1.0, 3.0)
            data.qpos[heave] += rng.uniform(-0.08, 0.04)
            if model == "half-mujoco":
                data.qpos[mj_model.joint("pitch").qposadr[0]] += rng.uniform(-0.02, 0.02)
            contact.traction_command_n[:] = rng.uniform(-20e3, 20e3, contact.traction_command_n.size)
            recorder.state[STATE_COMMAND : STATE_COMMAND + recorder.wheels] = contact.traction_command_n
            values = recorder.record(mj_model, data)
            forces = contact.evaluate(*contact.wheel_positions(data), contact.belly_point(data))
            for name, value in zip(names, values, strict=False):
                recorded[name].append(value)
                evaluated[name].append(getattr(forces, name))
    radial = contact.setup.tire_model == "radial"  # a one-ray radial tyre runs as the point tyre
    assert len(values) == len(OUTPUT_NAMES) + (2 if radial else 0)
    if not radial:
        assert forces.column_x_m is None
    floors = {"sinkage_m": 1e-6, "column_x_m": 1.0, "column_sinkage_m": 1e-6}
    for name in names[: len(values)]:
        reference, native = np.array(evaluated[name]), np.array(recorded[name])
        assert reference.shape == native.shape, name
        if name == "column_sinkage_m":  # NaN where a column is not loaded
            np.testing.assert_array_equal(np.isnan(native), np.isnan(reference))
        assert _close(reference, native, floors.get(name, 1.0)) <= TOLERANCE, name
    normal = np.array(evaluated["normal_force_n"])
    assert np.max(normal) > 1e3  # the wheels were loaded
    if snow.depth_m > 0 and snow.memory == "plastic":
        # Compaction resistance (both tyres) was recorded: more than the rolling resistance somewhere.
        resistance = np.array(recorded["motion_resistance_n"])
        assert np.any(resistance > ROLLING_RESISTANCE_COEFFICIENT * np.maximum(normal, 0.0) + 1.0)
    if setup.drive == "torque":
        assert np.max(np.abs(np.array(recorded["traction_n"]))) > 1e3
    else:
        assert np.all(np.array(recorded["traction_n"]) == 0.0)


def _random_rut(rng) -> RutMemory:
    """A rut with old presses, now and then a window moved on (``advance``) that holds the nodes from 0.1 m."""
    rut = RutMemory(-1.0, 2.0, 0.002)
    rut.sinkage_nodes_m[:] = rng.uniform(0.0, 0.05, rut.sinkage_nodes_m.size)
    if rng.uniform() < 0.5:
        rut.advance(-0.9)
    return rut


def _nodes(rut: RutMemory):
    return rut.sinkage_nodes_m.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), rut.sinkage_nodes_m.size


def _double(value: float) -> ctypes.c_double:
    return ctypes.c_double(float(value))


def test_wright_omega_is_scipys():
    """The plugin's Wright omega (its first guesses, then Fritsch, Shafer and Crowley's iteration; e^x far left)
    against scipy's, to a few ulps."""
    from scipy.special import wrightomega

    omega = load_plugin().snowcontact_wong_wright_omega
    x = np.concatenate([np.linspace(-60.0, 60.0, 4001), np.geomspace(1e-6, 1e16, 300), -np.geomspace(1e-6, 800, 300)])
    native = np.array([omega(float(value)) for value in x])
    reference = np.real(wrightomega(x))
    assert np.all(np.abs(native - reference) <= 8e-15 * np.abs(reference) + 1e-300)
    normal = x > -700.0  # w = e^x is a normal number: it solves w + log(w) = x to round-off
    residual = native[normal] + np.log(native[normal]) - x[normal]
    assert np.all(np.abs(residual) <= 4e-15 * np.maximum(np.abs(x[normal]), 1.0))


def test_sum_of_the_rays_in_range_is_numpys_to_the_bit():
    """The radial tyre sums its rays' forces over the rays it evaluated, the others zeros: np.sum of the whole
    fan (pairwise, eight lanes a block), bit for bit, for fans of every size and any range."""
    sum_within = load_plugin().snowcontact_wong_sum_within
    rng = np.random.default_rng(11)
    for _ in range(2000):
        count = int(rng.choice([int(rng.integers(0, 20)), int(rng.integers(100, 400)), 180]))
        first = int(rng.integers(-3, count + 3)) if count else 0
        end = int(rng.integers(first, count + 4)) if count else 0
        values = np.where(rng.uniform(size=count) < 0.5, -0.0, 0.0)  # zeros of either sign, as slack rays' fx
        inside = slice(max(first, 0), max(min(end, count), 0))
        loaded = rng.normal(size=values[inside].size) * 10.0 ** rng.integers(-6, 6)
        values[inside] = np.where(rng.uniform(size=loaded.size) < 0.2, values[inside], loaded)
        pointer = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        total = sum_within(pointer, count, first, end)
        assert total == np.sum(values) and np.signbit(total) == np.signbit(np.sum(values))


def test_compiled_commit_is_rut_memorys():
    commit_nodes = load_plugin().snowcontact_wong_commit_nodes
    rng = np.random.default_rng(3)
    for _ in range(300):
        reference = _random_rut(rng)
        compiled = reference.copy()
        x0 = rng.uniform(-1.2, 2.2)
        x1 = x0 + rng.choice([rng.uniform(-0.03, 0.03), 0.0, rng.uniform(-2.0, 2.0)])
        sinkage0, sinkage1 = rng.uniform(0.0, 0.06, 2)
        reference.commit(x0, x1, sinkage0, sinkage1)
        layout = (*_nodes(compiled), compiled.first_node, _double(compiled.start_m), _double(compiled.spacing_m))
        commit_nodes(*layout, *(_double(v) for v in (x0, x1, sinkage0, sinkage1)))
        np.testing.assert_array_equal(compiled.sinkage_nodes_m, reference.sinkage_nodes_m)


def test_compiled_press_is_rut_memorys():
    press_nodes = load_plugin().snowcontact_wong_press_nodes
    rng = np.random.default_rng(5)
    for _ in range(300):
        reference = _random_rut(rng)
        compiled = reference.copy()
        count = int(rng.integers(1, 40))
        column_x = np.sort(rng.uniform(-1.3, 2.3, count)) if count > 1 else rng.uniform(-1.3, 2.3, 1)
        if count > 3 and rng.uniform() < 0.3:
            column_x[2] = column_x[1]  # columns at the same x
        if count > 3 and rng.uniform() < 0.3:
            column_x[: count // 2] = column_x[: count // 2][::-1].copy()  # a buried tyre's rays cross behind it
        column_sinkage = rng.uniform(0.0, 0.07, count)
        column_sinkage[rng.uniform(size=count) < 0.3] = np.nan  # not loaded
        keep = np.isfinite(column_sinkage)
        if np.any(keep):
            reference.press(column_x[keep], column_sinkage[keep])
        layout = (*_nodes(compiled), compiled.first_node, _double(compiled.start_m), _double(compiled.spacing_m))
        columns = [values.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for values in (column_x, column_sinkage)]
        press_nodes(*layout, *columns, count)
        np.testing.assert_array_equal(compiled.sinkage_nodes_m, reference.sinkage_nodes_m)


RUN_SETUPS = {
    "report": REPORT,
    "point-vertical-torque": VehicleSetup("point", "vertical", "torque"),
    "radial-normal-torque": VehicleSetup(),
    "radial-normal-constant-speed": VehicleSetup("radial", "normal", "constant-speed"),
}
SENSOR_TOLERANCE = 1e-11
"""The wheel's acceleration under the radial tyre, a sensor. Where a column stands exactly on the rut (a quarter
car at rest in its own run-in rut, pressed from that very sinkage) the law has two one-sided derivatives, and the
plugin and the reference take either as their last bits fall: the base's Jacobian then differs by 1e-4 in one
entry. It moves the stages' forces and, where a base serves two steps, gives the outputs at the end of the first:
the forces and ruts still agree to 1e-12 (the normal force to 6e-13), the wheel's acceleration in the first steps
of the quarter car's run to 7.5e-12 of its range."""
RUN_OUTPUTS = (
    "normal_force_n",
    "sinkage_m",
    "longitudinal_force_n",
    "motion_resistance_n",
    "drive_torque_nm",
    "wheel_z_m",
    "wheel_accel_mps2",  # a sensor: of the state each step starts from, with the rut and command it uses
)


RUN_CASES = [
    pytest.param(
        model,
        name,
        id=f"{name}-{model}",
        # The half-car's radial runs take 40-50 s each in the Python loop; test_native_setups runs its default
        # setup in the quick suite.
        marks=pytest.mark.slow if model == "half-mujoco" and name.startswith("radial") else (),
    )
    for model in MODELS
    for name in RUN_SETUPS
]


@pytest.mark.parametrize(("model", "setup_name"), RUN_CASES)
def test_compiled_plastic_run_records_and_ruts_as_the_python_run(model, setup_name, monkeypatch):
    """A compiled plastic run (the plugin's forces, outputs and presses) gives the Python run's outputs and
    sensors, does not call ``evaluate`` per step, and leaves the same rut (to round-off: the plugin's Wright
    omega and logarithms are not scipy's and numpy's to the last bit)."""
    setup = RUN_SETUPS[setup_name]
    scenario = _scenario(SnowCover(0.145, memory="plastic"))
    ruts = {backend: RutMemory(-5.0, 10.0) for backend in ("python", "compiled")}
    python = simulate(scenario, model, rut=ruts["python"], backend="python", setup=setup)
    calls = []
    evaluate = WongContact.evaluate

    def counted(self, *args, **kwargs):
        calls.append(1)
        return evaluate(self, *args, **kwargs)

    monkeypatch.setattr(WongContact, "evaluate", counted)
    compiled = simulate(scenario, model, rut=ruts["compiled"], backend="compiled", setup=setup)
    assert len(calls) < 100 < compiled.time_s.size  # the initial statics and the drive's start only
    np.testing.assert_array_equal(compiled.time_s, python.time_s)
    for wheel in python.wheels:
        reference, native = python.wheels[wheel], compiled.wheels[wheel]
        assert np.max(reference["sinkage_m"]) > 0.01
        for name in RUN_OUTPUTS:
            floor = 1e-6 if name == "sinkage_m" else 1.0
            radial_sensor = name == "wheel_accel_mps2" and setup.tire_model == "radial"
            assert _close(reference[name], native[name], floor) <= (SENSOR_TOLERANCE if radial_sensor else TOLERANCE), (
                wheel,
                name,
            )
        # Compaction resistance is recorded for both tyres: above the rolling resistance where the snow is new.
        assert np.max(native["motion_resistance_n"] - ROLLING_RESISTANCE_COEFFICIENT * native["normal_force_n"]) > 1.0
    np.testing.assert_allclose(ruts["compiled"].sinkage_nodes_m, ruts["python"].sinkage_nodes_m, rtol=0, atol=1e-14)
    assert np.max(ruts["compiled"].sinkage_nodes_m) > 0.01
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize(("model", "run_up_m"), [("quarter-mujoco", 2.0), ("full-mujoco", 0.5)])
def test_compiled_loop_stops_where_the_python_loop_stops(model, run_up_m):
    """A weak drive in deep snow stalls at bump 1's face: both loops stop at the same step and place, also with
    two tracks (two plugin instances, the first keeping the drive's limit flag)."""
    scenario = obstacle_scenario(
        HMMWV, "bump1", 3.0, run_up_m=run_up_m, run_out_m=run_up_m, snow=SnowCover(0.3, 0.25), profile="point"
    )
    setup = VehicleSetup("point", "normal", "torque", wheel_torque_limit_nm=350.0)
    runs = {backend: simulate(scenario, model, backend=backend, setup=setup) for backend in BACKENDS}
    python, compiled = runs["python"], runs["compiled"]
    assert python.stopped_at_m is not None
    assert compiled.stopped_at_m == pytest.approx(python.stopped_at_m, abs=1e-12)
    np.testing.assert_array_equal(compiled.time_s, python.time_s)
    assert _close(python.body["speed_mps"], compiled.body["speed_mps"], 1.0) <= TOLERANCE
