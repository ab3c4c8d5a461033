"""The ``Result`` of a MuJoCo run's block of rows, and the frames of its snow field.

The step loops record, per step, the state, the sensors and the contact's outputs (``OUTPUTS``); a block of
them becomes a ``Result`` here, checked physical, with the body columns its model's entry names
(``models.Model.body_outputs``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from snowcontact.errors import SimulationDiverged, check_physical
from snowcontact.result import Result, SnowFieldFrames
from snowcontact.snow import SnowField

if TYPE_CHECKING:
    from snowcontact.multibody.prepare import PreparedRun
    from snowcontact.runs import ResolvedRun

OUTPUTS = (
    "normal_force_n",
    "vertical_force_n",
    "sinkage_m",
    "longitudinal_force_n",
    "motion_resistance_n",
    "traction_n",
    "belly_load_n",
    "belly_drag_n",
)
"""Per-wheel outputs of the contact a run records at every step (``WheelForces`` attributes)."""
FRAME_INTERVAL_S = 0.1
"""Time between recorded frames of a snow field, s (recordings may space them more on long runs)."""
FRAME_NODE_STRIDE = 10
"""A recorded frame of a snow field keeps every 10th node along the track (2 cm, as across): a rut changes over a tyre's
footprint, not over millimetres; across the lane it keeps every strip (ruts have edges there)."""


FRAME_NODES = slice(None, None, FRAME_NODE_STRIDE)


def frame_level_m(field: SnowField) -> np.ndarray:
    return field.initial_level_m[:, FRAME_NODES] - field.sinkage_m[:, FRAME_NODES]


def field_frames(field: SnowField, time_s: list[float], level_m: list[np.ndarray]) -> SnowFieldFrames:
    # Copies: the frames are a result of their own, the field the snow that later passes press.
    grid = field.x_m[FRAME_NODES], field.y_m, field.ground_m[:, FRAME_NODES], field.initial_level_m[:, FRAME_NODES]
    return SnowFieldFrames(*(values.copy() for values in grid), time_s, np.stack(level_m))


def result_block(
    prepared: PreparedRun, run: ResolvedRun, rows: dict, stopped_at_m: float | None, first_step: int
) -> Result:
    """The ``Result`` of a block of recorded rows (states, sensors, contact outputs), checked physical."""
    mj_model, prefixes, scenario = prepared.mj_model, prepared.wheel_prefixes, run.scenario
    time_s, qpos, qvel, sensors = rows["time"], rows["qpos"], rows["qvel"], rows["sensors"]
    outputs = {name: values[:, prepared.row_wheels] for name, values in rows["outputs"].items()}  # model wheel order
    _check_finite(time_s, sensors, first_step)

    def sensor(name: str, axis: int) -> np.ndarray:
        return sensors[:, mj_model.sensor(name).adr[0] + axis]

    gravity = -mj_model.opt.gravity[2]
    wheel_x = np.column_stack([sensor(f"{p}wheel_pos", 0) for p in prefixes])
    wheel_z = np.column_stack([sensor(f"{p}wheel_pos", 2) for p in prefixes])
    accel_cg = sensor("chassis_acc", 2) - gravity
    wheel_accel = np.column_stack([sensor(f"{p}wheel_acc", 2) for p in prefixes]) - gravity
    check_physical(
        time_s,
        {
            "normal_force_n": outputs["normal_force_n"],
            "sinkage_m": outputs["sinkage_m"],
            "qpos": qpos,
            "body_accel_mps2": accel_cg,
            "wheel_accel_mps2": wheel_accel,
        },
        max(float(c.window.track.max_sinkage_m.max()) for c in prepared.contacts),  # the deepest z_w sampled
        scenario.unilateral or run.ground_contact == "native",
        first_step,
    )
    body = {"body_z_m": qpos[:, mj_model.joint("heave").qposadr[0]] + mj_model.body("chassis").pos[2]}
    for output in run.model.body_outputs:
        if output.joint is not None:
            body[output.column] = qpos[:, mj_model.joint(output.joint).qposadr[0]]
        else:
            body[output.column] = sensor(output.accel_sensor, 2) - gravity
    body["speed_mps"] = qvel[:, mj_model.joint("travel").dofadr[0]]
    # The snow's support of the belly and its drag: the wheels' shares summed (the belly's own outputs).
    body["belly_load_n"] = outputs["belly_load_n"].sum(axis=1)
    body["belly_drag_n"] = outputs["belly_drag_n"].sum(axis=1)
    wheels = {}
    for contact, (_, track_wheels) in zip(prepared.contacts, prepared.tracks, strict=True):
        ground = contact.scenario.ground.elevation_m(wheel_x[:, track_wheels])
        surface = contact.window.surface_m(wheel_x[:, track_wheels]) - outputs["sinkage_m"][:, track_wheels]
        for index, i in enumerate(track_wheels):
            wheels[i] = {
                "x_m": wheel_x[:, i],
                "ground_m": ground[:, index],
                "surface_m": surface[:, index],
                "normal_force_n": outputs["normal_force_n"][:, i],
                "vertical_force_n": outputs["vertical_force_n"][:, i],
                "sinkage_m": outputs["sinkage_m"][:, i],
                "wheel_z_m": wheel_z[:, i],
                "wheel_accel_mps2": wheel_accel[:, i],
                "longitudinal_force_n": outputs["longitudinal_force_n"][:, i],
                "motion_resistance_n": outputs["motion_resistance_n"][:, i],
                "drive_torque_nm": outputs["traction_n"][:, i] * contact.rolling_radius_m,
            }
    named = {wheel_name(prefix): wheels[i] for i, prefix in enumerate(prefixes)}
    return Result(run.model.name, time_s, wheel_x[:, 0], named, body, scenario, stopped_at_m, run.setup)


def wheel_name(prefix: str) -> str:
    """The result's name of the wheel whose MJCF names start with ``prefix`` (``front`` for the quarter-car)."""
    return prefix.removesuffix("_") or "front"


def _check_finite(time_s: np.ndarray, sensors: np.ndarray, first_step: int = 0) -> None:
    bad = ~np.all(np.isfinite(sensors), axis=1)
    if np.any(bad):
        step = int(np.argmax(bad))
        raise SimulationDiverged(float(time_s[step]), first_step + step, "MuJoCo sensor data", float("nan"))
