"""The four-wheel model: two half-cars side by side on a rigid frame, and a cab on four body mounts.

Physics checks: the corner loads are the half-car's and symmetric, the frame and cab
together are the half-cars' body, the cab's modes on its mounts are the design's, and
the body rolls the way a hand argument says.
"""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from snowcontact import ParameterError, SnowCover, VehicleSetup, obstacle_scenario, road_scenario, vehicle
from snowcontact.multibody.calibration import home_keyframe_qpos
from snowcontact.multibody.mjcf import (
    CAB_JOINTS,
    FULL_CAR_WHEELS,
    compile_scene,
    full_car_xml,
    scene_xml,
    wheel_prefixes,
)
from snowcontact.multibody.publish import MODELS_DIR
from snowcontact.params import CAB_MOUNT_FREQUENCY_HZ, STANDARD_GRAVITY_MPS2
from snowcontact.result import nrmse
from snowcontact.runs import simulate
from snowcontact.vehicles import FullCar, HalfCar

HALF = HalfCar.from_front_corner(vehicle("hmmwv"))
FULL = FullCar.from_half_car(HALF)
FULL_DIR = MODELS_DIR / "hmmwv_full"


def _committed_solref() -> str:
    model = mujoco.MjModel.from_xml_path(str(FULL_DIR / "hmmwv_full.xml"))
    stiffness, damping = model.geom("front_left_tire_collider").solref
    return f"{stiffness:.4g} {damping + 0.0:.4g}"


def _at_home(cab_mounts: bool) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The vehicle on flat ground at its home keyframe (the committed one, or solved for the rigid cab)."""
    if cab_mounts:
        model = mujoco.MjModel.from_xml_path(str(FULL_DIR / "scene.xml"))
    else:
        vehicle_xml = full_car_xml(FULL, _committed_solref(), cab_mounts=False)
        vehicle_xml = full_car_xml(FULL, _committed_solref(), home_keyframe_qpos(vehicle_xml), cab_mounts=False)
        model = compile_scene(vehicle_xml, scene_xml("vehicle.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return model, data


def _wheel_loads_n(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    """Normal contact force under each wheel, N, by prefix."""
    loads = dict.fromkeys(wheel_prefixes(model), 0.0)
    force = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        wheel = next(model.body(model.geom_bodyid[g]).name for g in (contact.geom1, contact.geom2) if g != 0)
        mujoco.mj_contactForce(model, data, i, force)
        loads[wheel.removesuffix("wheel")] += force[0]
    return loads


def test_full_car_is_two_half_cars_with_the_cab_carved_out_of_their_body():
    assert FULL.corners == (HALF.front, HALF.front, HALF.rear, HALF.rear)
    assert FULL.sprung_mass_kg == pytest.approx(2 * HALF.sprung_mass_kg, rel=1e-12)
    assert FULL.frame_mass_kg + FULL.cab_mass_kg == pytest.approx(FULL.sprung_mass_kg, rel=1e-12)
    assert FULL.half_car == HALF
    # Project Chrono's HMMWV chassis: roll gyration radius sqrt(1078.52 / 2086.52) = 0.719 m.
    assert math.sqrt(FULL.roll_inertia_kg_m2 / FULL.sprung_mass_kg) == pytest.approx(0.7190, abs=1e-4)
    assert FULL.cab_frequency_hz == pytest.approx(10.0, rel=1e-12)
    assert FULL.cab_damping_ratio == pytest.approx(0.15, rel=1e-12)


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"cab_mass_fraction": 1.2}, "cab_mass_fraction"),
        ({"cab_mass_fraction": 0.9}, "cab_mass_kg"),  # the frame would be left with no valid inertia
        ({"cab_frequency_hz": 0.0}, "cab_frequency_hz"),
        ({"track_width_m": -1.0}, "track_width_m"),
        ({"mount_spacing_m": (1.5,)}, "mount_spacing_m"),
        ({"cab_size_m": (1.8, 0.0, 1.1)}, "cab_size_m"),
    ],
)
def test_bad_full_car_input_is_one_parameter_error(change, name):
    with pytest.raises(ParameterError) as error:
        FullCar.from_half_car(HALF, **change)
    assert error.value.name == name and "\n" not in str(error.value)


def test_frame_and_cab_compiled_together_are_the_body_at_its_centre_of_mass():
    """MuJoCo's compiled frame (principal axes) and cab give back the body: mass, CG and inertia."""
    model = mujoco.MjModel.from_xml_string(full_car_xml(FULL, _committed_solref(), cab_mounts=False))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    origin = data.body("chassis").xpos
    mass, moment, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    for name in ("chassis", "cab"):
        body = data.body(name)
        m = model.body(name).mass[0]
        rotation = body.ximat.reshape(3, 3)
        d = body.xipos - origin
        inertia += rotation @ np.diag(model.body(name).inertia) @ rotation.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        mass += m
        moment += m * d
    assert mass == pytest.approx(FULL.sprung_mass_kg, rel=1e-9)
    np.testing.assert_allclose(moment / mass, 0.0, atol=1e-9)
    expected = np.diag([FULL.roll_inertia_kg_m2, FULL.pitch_inertia_kg_m2, FULL.yaw_inertia_kg_m2])
    np.testing.assert_allclose(inertia, expected, rtol=0, atol=1e-6 * FULL.yaw_inertia_kg_m2)


def test_every_wheel_hangs_on_at_most_seven_joints_in_the_documented_order():
    model = mujoco.MjModel.from_xml_string(full_car_xml(FULL, _committed_solref(), driven=True))
    assert wheel_prefixes(model) == list(FULL_CAR_WHEELS)
    for prefix in FULL_CAR_WHEELS:
        chain, body = [], model.body(f"{prefix}wheel").id
        while body != 0:
            start, count = model.body_jntadr[body], model.body_jntnum[body]
            chain = [model.joint(j).name for j in range(start, start + count)] + chain
            body = model.body_parentid[body]
        assert chain == [
            "travel",
            "heave",
            "pitch",
            "roll",
            f"{prefix}longitudinal",
            f"{prefix}suspension",
            f"{prefix}spin",
        ]
        side = 1.0 if "left" in prefix else -1.0
        assert model.body(f"{prefix}carrier").pos[1] == side * FULL.track_width_m / 2


def test_the_bump_meshes_span_both_tracks():
    model = mujoco.MjModel.from_xml_path(str(FULL_DIR / "scene_bump1.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # MuJoCo stores a mesh in its principal frame: place its vertices in the world through the geom.
    mesh, geom = model.mesh("bump"), data.geom("bump")
    vertices = model.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
    y = (vertices @ geom.xmat.reshape(3, 3).T + geom.xpos)[:, 1]
    reach = FULL.track_width_m / 2 + FULL.front_left.tire_width_m / 2
    assert y.min() < -reach and y.max() > reach


@pytest.mark.parametrize("cab_mounts", [True, False], ids=["cab-on-mounts", "rigid-cab"])
def test_static_corner_loads_sum_to_the_weight_split_as_the_half_car_and_left_equals_right(cab_mounts):
    model, data = _at_home(cab_mounts)
    for _ in range(round(1.0 / model.opt.timestep)):  # settle: the keyframe must hold
        mujoco.mj_step(model, data)
    loads = _wheel_loads_n(model, data)
    weight_n = model.body_subtreemass[model.body("chassis").id] * STANDARD_GRAVITY_MPS2
    assert weight_n == pytest.approx(FULL.weight_n, rel=1e-9)
    assert sum(loads.values()) == pytest.approx(weight_n, rel=0.005)
    front_share = (loads["front_left_"] + loads["front_right_"]) / sum(loads.values())
    half_front_share = HALF.front.static_load_n / (HALF.front.static_load_n + HALF.rear.static_load_n)
    assert front_share == pytest.approx(half_front_share, rel=0.005)
    for axle in ("front", "rear"):
        left, right = loads[f"{axle}_left_"], loads[f"{axle}_right_"]
        assert abs(left - right) <= 1e-9 * left, f"{axle}: left {left} N, right {right} N"
    # A symmetric vehicle on symmetric ground does not roll.
    assert abs(data.joint("roll").qpos[0]) < 1e-9
    if cab_mounts:
        assert abs(data.joint("cab_roll").qpos[0]) < 1e-9


def test_home_keyframe_is_level_and_the_cab_rests_at_its_design_height():
    model = mujoco.MjModel.from_xml_path(str(FULL_DIR / "hmmwv_full.xml"))
    home = model.key("home").qpos
    assert abs(home[model.joint("roll").qposadr[0]]) < 1e-9
    # The mount springs are preloaded with the cab's weight: the cab barely moves on the frame.
    for joint in CAB_JOINTS:
        assert abs(home[model.joint(joint).qposadr[0]]) < 1e-6


def _linearised(model: mujoco.MjModel, data: mujoco.MjData, step: float = 1e-6) -> np.ndarray:
    """Continuous-time A of d(q, v)/dt = A (q, v) about the current state, by central differences of qacc.

    (The vehicle has hinges and slides only, so qpos and qvel have the same coordinates.)
    """
    nv = model.nv
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    a = np.zeros((2 * nv, 2 * nv))
    a[:nv, nv:] = np.eye(nv)
    q0, v0 = data.qpos.copy(), data.qvel.copy()
    for column in range(2 * nv):
        accelerations = []
        for sign in (1.0, -1.0):
            data.qpos[:], data.qvel[:] = q0, v0
            (data.qpos if column < nv else data.qvel)[column % nv] += sign * step
            mujoco.mj_forward(model, data)
            accelerations.append(data.qacc.copy())
        a[nv:, column] = (accelerations[0] - accelerations[1]) / (2 * step)
    data.qpos[:], data.qvel[:] = q0, v0
    return a


def _mode(eigenvalues: np.ndarray, vectors: np.ndarray, dof: int) -> complex:
    """The continuous-time eigenvalue whose mode moves ``dof`` the most, relative to its other positions."""
    positions = vectors[: vectors.shape[0] // 2]
    share = np.abs(positions[dof]) / np.linalg.norm(positions, axis=0)
    return eigenvalues[np.argmax(np.where(eigenvalues.imag > 0, share, -1.0))]


def test_cab_modes_on_its_mounts_are_the_design_frequency_and_damping():
    """Linearised about home with the frame held (huge armature on its joints): the cab alone on four mounts.

    Heave: omega^2 = 4 k / m_cab, the design 10 Hz and damping ratio 0.15 exactly (the mounts
    stay vertical). Pitch and roll: 4 k a^2 / I over the mount half-spacing a, less about
    1 % in frequency: each mount's compressive preload F over its length L softens the
    cab's tilt by F / L times the cab-floor drop squared (1.3 % and 2.1 % in stiffness).
    """
    model, data = _at_home(cab_mounts=True)
    for joint in ("heave", "pitch", "roll"):
        model.dof_armature[model.joint(joint).dofadr[0]] = 1e9
    eigenvalues, vectors = np.linalg.eig(_linearised(model, data))
    k, m = FULL.mount_stiffness_n_per_m, FULL.cab_mass_kg
    along, across = (s / 2 for s in FULL.mount_spacing_m)
    cab_xx, cab_yy, _ = FULL.cab_inertia_kg_m2
    heave = _mode(eigenvalues, vectors, model.joint("cab_heave").dofadr[0])
    assert abs(heave) == pytest.approx(math.sqrt(4 * k / m), rel=0.005)
    assert abs(heave) / (2 * math.pi) == pytest.approx(CAB_MOUNT_FREQUENCY_HZ, rel=0.005)
    assert -heave.real / abs(heave) == pytest.approx(FULL.cab_damping_ratio, rel=0.01)
    for joint, stiffness, inertia in (("cab_pitch", 4 * k * along**2, cab_yy), ("cab_roll", 4 * k * across**2, cab_xx)):
        mode = _mode(eigenvalues, vectors, model.joint(joint).dofadr[0])
        assert abs(mode) == pytest.approx(math.sqrt(stiffness / inertia), rel=0.015), joint


def test_with_a_rigid_cab_the_body_modes_on_symmetric_ground_are_the_half_cars():
    """Two half-cars side by side, welded: heave and pitch are one half-car's (linearised about home).

    Not to round-off: each model's tyre solref is calibrated on its own compiled model.
    The cab on its mounts lowers them a little (a softer path for a fifth of the body).
    """
    half = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "hmmwv_half" / "scene.xml"))
    half_data = mujoco.MjData(half)
    mujoco.mj_resetDataKeyframe(half, half_data, half.key("home").id)
    mujoco.mj_forward(half, half_data)
    half_modes = np.linalg.eig(_linearised(half, half_data))
    for cab_mounts, tolerance in ((False, 0.002), (True, 0.01)):
        model, data = _at_home(cab_mounts)
        modes = np.linalg.eig(_linearised(model, data))
        for joint in ("heave", "pitch"):
            expected = _mode(*half_modes, half.joint(joint).dofadr[0])
            mode = _mode(*modes, model.joint(joint).dofadr[0])
            assert abs(mode) == pytest.approx(abs(expected), rel=tolerance), (joint, cab_mounts)
            assert mode.real / abs(mode) == pytest.approx(expected.real / abs(expected), rel=tolerance)


def test_pushing_the_left_side_down_rolls_the_body_negative_by_the_roll_stiffness():
    """Roll is a hinge about +x and left is +y: by the right-hand rule a positive roll turns +y
    towards +z, lifting the left side, so pushing the left side down gives a negative roll.

    Its size: the torque F t/2 over the roll stiffness of the four corners, each the
    suspension spring in series with the tyre at t/2 from the centre line, less the
    sprung weight times the ride height: the body rolls about its centre of mass and
    the wheels, fixed to it sideways, swing their tyre forces (acting below the wheel
    centres) sideways by the ride height times the roll, against the roll stiffness.
    """
    model, data = _at_home(cab_mounts=True)
    force_n, half_track = 2000.0, FULL.track_width_m / 2
    chassis = data.body("chassis")
    point = chassis.xpos + chassis.xmat.reshape(3, 3) @ np.array([0.0, half_track, 0.0])
    mujoco.mj_applyFT(model, data, np.array([0.0, 0.0, -force_n]), np.zeros(3), point, chassis.id, data.qfrc_applied)
    for _ in range(round(3.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    roll = data.joint("roll").qpos[0]
    assert roll < 0.0

    def series(corner):
        return (
            corner.spring_stiffness_n_per_m
            * corner.tire_stiffness_n_per_m
            / (corner.spring_stiffness_n_per_m + corner.tire_stiffness_n_per_m)
        )

    roll_stiffness = half_track**2 * sum(series(c) for c in FULL.corners)
    swing = sum(c.sprung_mass_kg * STANDARD_GRAVITY_MPS2 * c.ride_height_m for c in FULL.corners)
    assert roll == pytest.approx(-force_n * half_track / (roll_stiffness - swing), rel=0.01)
    assert np.all(np.abs(data.qvel) < 1e-3), "settled"


def test_without_mounts_the_cab_is_welded_and_the_sensors_stay():
    rigid = mujoco.MjModel.from_xml_string(full_car_xml(FULL, _committed_solref(), cab_mounts=False))
    mounted = mujoco.MjModel.from_xml_string(full_car_xml(FULL, _committed_solref()))
    assert rigid.body("cab").jntnum[0] == 0 and rigid.ntendon == 0
    assert mounted.nq == rigid.nq + len(CAB_JOINTS) and mounted.ntendon == 4
    sensors = [mounted.sensor(i).name for i in range(mounted.nsensor)]
    assert sensors == [rigid.sensor(i).name for i in range(rigid.nsensor)]
    assert {"chassis_acc", "cab_acc", "seat_acc"} <= set(sensors)
    assert rigid.site_bodyid[rigid.site("seat").id] == rigid.body("cab").id


# -- runs of the full car on the snow contact (multibody) ------------------------------------------------


def _crossing(obstacle_side: str = "both", **options):
    snow = SnowCover(0.145, memory="plastic")
    return obstacle_scenario(
        vehicle("hmmwv"), "bump1", snow=snow, run_up_m=1.0, run_out_m=1.5, obstacle_side=obstacle_side, **options
    )


@pytest.mark.parametrize("setup", [VehicleSetup.as_in_report(), VehicleSetup()], ids=["report", "default"])
def test_a_symmetric_crossing_does_not_roll_and_loads_left_as_right(setup):
    result = simulate(_crossing(), "full-mujoco", setup=setup)
    assert np.max(np.abs(result.body["roll_rad"])) < 1e-9
    for axle in ("front", "rear"):
        left, right = result.wheels[f"{axle}_left"], result.wheels[f"{axle}_right"]
        scale = float(np.max(left["normal_force_n"]))
        assert np.max(np.abs(left["normal_force_n"] - right["normal_force_n"])) <= 1e-9 * scale
        np.testing.assert_allclose(left["sinkage_m"], right["sinkage_m"], rtol=0, atol=1e-12)


def test_a_bump_under_the_left_track_rolls_the_body_left_side_up():
    """Hand argument: the left wheels climb first, their springs push the left of the body up; rolling about +x
    with +y to the left, that is positive roll. Only the left wheels meet the bump; the right ones stay on flat
    snow."""
    result = simulate(_crossing("left"), "full-mujoco", setup=VehicleSetup.as_in_report())
    roll = result.body["roll_rad"]
    first = np.argmax(np.abs(roll) > 1e-4)  # the first clear response
    assert roll[first] > 0.0
    assert np.max(roll) > 1e-2 and np.max(roll) > -np.min(roll)
    bump = result.scenario.ground
    np.testing.assert_array_equal(result.wheels["front_right"]["ground_m"], 0.0)
    assert np.max(result.wheels["front_left"]["ground_m"]) == pytest.approx(bump.height_m, rel=1e-3)
    right_flat = result.wheels["front_right"]["normal_force_n"]
    assert np.ptp(right_flat) < 0.5 * np.ptp(result.wheels["front_left"]["normal_force_n"])


def test_with_a_rigid_cab_and_no_roll_the_full_car_is_the_half_car():
    """On a bump across the lane the full car does not roll; with its cab rigid on the frame each side is the
    half-car (the same corners, half the body's mass and pitch inertia)."""
    scenario = _crossing()
    setup = VehicleSetup.as_in_report()
    half = simulate(scenario, "half-mujoco", setup=setup)
    full = simulate(scenario, "full-mujoco", setup=dataclasses.replace(setup, cab_mounts=False))
    for axle in ("front", "rear"):
        assert nrmse(full.wheels[f"{axle}_left"]["normal_force_n"], half.wheels[axle]["normal_force_n"]) < 0.01
    assert nrmse(full.body["pitch_rad"], half.body["pitch_rad"]) < 0.01


def test_the_cli_runs_the_full_car_and_writes_its_columns(tmp_path):
    from snowcontact.cli import main

    out = tmp_path / "full.csv"
    argv = ["run", "--model", "full-mujoco", "--obstacle", "bump1", "--obstacle-side", "left", "--quiet"]
    assert main([*argv, "--cab-mounts", "off", "--run-up-m", "1", "--run-out-m", "1", "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    per_wheel = ["ground_m", "surface_m", "normal_force_n", "sinkage_m", "wheel_z_m"]
    for wheel in ("front_left", "front_right", "rear_left", "rear_right"):
        assert all(f"{wheel}_{name}" in header for name in per_wheel), wheel
    body = ["body_z_m", "pitch_rad", "roll_rad", "body_accel_cg_mps2", "cab_accel_mps2", "body_accel_seat_mps2"]
    assert header[header.index("body_z_m") : header.index("body_z_m") + len(body)] == body
    assert main(["run", "--model", "half-mujoco", "--obstacle-side", "left", "--quiet"]) == 2


def test_an_iso_road_gives_the_full_car_a_second_independent_track_of_its_class():
    scenario = road_scenario(vehicle("hmmwv"), "C", 400.0, seed=5, speed_kmh=20.0)
    x = np.arange(5.0, 400.0, 0.05)
    left, right = scenario.on_side("left").ground.elevation_m(x), scenario.on_side("right").ground.elevation_m(x)
    np.testing.assert_array_equal(left, scenario.ground.elevation_m(x))  # the left track is the one-track road
    assert np.std(right) == pytest.approx(np.std(left), rel=0.3)  # the same class
    assert abs(np.corrcoef(np.diff(left), np.diff(right))[0, 1]) < 0.1  # independent phases (slopes: short waves)
    short = road_scenario(vehicle("hmmwv"), "C", 15.0, seed=5, speed_kmh=20.0)
    result = simulate(short, "full-mujoco", setup=VehicleSetup.as_in_report())
    assert np.sqrt(np.mean(result.body["roll_rad"] ** 2)) > 1e-3  # the tracks differ: the body rolls


def test_native_contact_reports_every_wheel_of_the_full_car_and_carries_its_weight():
    """Native contact of the full car gives a normal force to each of its four wheels (it reported only the left
    track's and failed); on flat bare ground at rest they carry the whole vehicle's weight."""
    flat = obstacle_scenario(vehicle("hmmwv"), "flat", run_up_m=1.0, run_out_m=0.5, profile="point")
    result = simulate(flat, "full-mujoco", "native")
    assert set(result.wheels) == {"front_left", "front_right", "rear_left", "rear_right"}
    total_n = sum(wheel["normal_force_n"][0] for wheel in result.wheels.values())
    assert total_n == pytest.approx(FULL.weight_n, rel=0.01)
    for axle in ("front", "rear"):
        left, right = result.wheels[f"{axle}_left"], result.wheels[f"{axle}_right"]
        np.testing.assert_allclose(left["normal_force_n"], right["normal_force_n"], rtol=1e-9)
