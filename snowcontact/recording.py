"""Rerun recordings of runs: the only module of snowcontact that imports rerun.

A recording holds, on two timelines (``time``: simulation time; ``distance_mm``:
position of the front wheel along the track, whole millimetres):

- ``wheels/<wheel>/<quantity>/<run>``: normal force, sinkage, surface and ground
  height of each wheel (``front``; ``rear`` for the half-car), one series per run
  (``mujoco``, ``analytic``, ...) so compared runs share a plot;
- ``body/<quantity>/<run>``: body acceleration (CG and seat for the half-car), pitch,
  forward speed; the MuJoCo models' wheels add their longitudinal force, motion
  resistance and drive torque;
- ``profile/<line>``: ground, virgin snow surface and each wheel's compacted rut
  along x, logged against ``distance_mm`` so they grow as the wheels pass; over a
  built-in ground, ``profile/surfaces/<surface>_snow_m`` beside them: the virgin
  surface each reading (uniform, deposited, level) would give;
- ``world/...``: a 3D scene: ``world/ground``, ``world/bump``, the moving
  ``world/body`` and ``world/<wheel>_wheel``; the snow either as
  ``world/snow_field``, a height map of a run's 2-D snow field (``Result.snow_field``)
  whose ruts grow frame by frame on both timelines, or, for a run without one, the
  virgin ``world/snow`` and each wheel's final rut ``world/rut/<wheel>``.

Whole arrays go in with ``send_columns``; a default blueprint lays them out and
opens on ``distance_mm``, so the rut profile reads along the track at once (the
time series too; switch the timeline to ``time`` for time plots) and playback
runs at the vehicle's speed. A file's recording id comes from its path: the same
run saved twice is the same recording (the same values and id; rerun's chunk ids and
start time differ, so not the same bytes), two files never merge in one viewer.
"""

from __future__ import annotations

import dataclasses
import math
import os
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from snowcontact.errors import ParameterError
from snowcontact.output import atomic_path
from snowcontact.params import HMMWV_TRACK_WIDTH_M
from snowcontact.result import ALONG_TRACK_COLUMNS, Result, SnowFieldFrames
from snowcontact.scenario import SNOW_SURFACES
from snowcontact.terrain import CircularBump, bump_mesh
from snowcontact.vehicles import HalfCar

APPLICATION_ID = "snowcontact"
FRAMES_PER_SECOND_3D = 100
"""Rate of the 3D vehicle pose (every step would only bloat the file)."""
LANE_HALF_WIDTH_M = 1.8
SNOW_FIELD_MAX_VERTICES = (200, 60)
"""Most vertices of the snow field's height map along x and across y; a larger grid is decimated
(``snow_field_decimation``): about 12,000 vertices, 190 kB a frame before compression."""
RUT_COLOR_STOPS = (
    (0.0, (255, 255, 255)),
    (0.5, (110, 160, 230)),
    (1.0, (15, 30, 110)),
)
"""Height-map colour against rut depth over the colour scale: white virgin snow, light blue, dark blue the deepest."""
RUT_COLOR_MIN_SCALE_M = 1e-3
"""Least colour scale: a field with ruts shallower than this shows them in pale colours, not at full scale."""
RUN_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))
"""One colour per run (condition) in every panel, in the runs' order (matplotlib's first six): its wheels and
body series in shades of it (``series_color``)."""
PROFILE_COLORS = {
    "ground_m": (90, 90, 90),
    "virgin_snow_m": (175, 205, 255),
    "uniform_snow_m": (120, 170, 120),
    "deposited_snow_m": (230, 90, 230),
    "level_snow_m": (210, 140, 80),
    "front": (0, 0, 128),
    "front_left": (0, 0, 128),
    "front_right": (0, 150, 150),
    "rear": (200, 0, 120),
    "rear_left": (200, 0, 120),
    "rear_right": (128, 128, 0),
}
"""The rut profile's lines (and the 3D ruts): ground, virgin snow and each wheel's rut, each its own colour and
none a run's (``RUN_COLORS``): the profile shows one run, its wheels apart."""
BACKGROUND_3D = (38, 44, 56)
"""The 3-D view's background: dark, so that white snow and the grey ground stand out."""
SNOW_ALBEDO = (240, 245, 255, 200)
GROUND_ALBEDO = (110, 105, 100)


def body_series(result: Result) -> dict[str, np.ndarray]:
    """The body's series by their recording names (``accel_seat_mps2``, ``pitch_rad``, ...)."""
    return {name.removeprefix("body_"): values for name, values in result.body.items()}


def _time_index(result: Result, rows: slice | np.ndarray = slice(None)) -> list[rr.TimeColumn]:
    # timedelta64 keeps whole nanoseconds exactly (float seconds would be truncated).
    nanoseconds = np.round(result.time_s[rows] * 1e9).astype("timedelta64[ns]")
    distance_mm = np.round(result.x_m[rows] * 1e3).astype(np.int64)
    return [rr.TimeColumn("time", duration=nanoseconds), rr.TimeColumn("distance_mm", sequence=distance_mm)]


_BODY_NAMES = {
    "accel_seat_mps2": "seat",
    "accel_cg_mps2": "CG",
    "accel_mps2": "body",
    "cab_accel_mps2": "cab",
    "pitch_rad": "pitch",
    "roll_rad": "roll",
    "speed_mps": "speed",
    "z_m": "height",
}
"""Short names of the body series in the plots' legends."""


def series_color(run: int, shade: int = 0, shades: int = 1) -> tuple[int, int, int]:
    """The colour of a run's series: ``RUN_COLORS[run]``, its ``shade``-th of ``shades`` (the wheels, front to
    rear; the body's accelerations) lighter towards white by up to 55 %."""
    base = np.array(RUN_COLORS[run % len(RUN_COLORS)], dtype=float)
    lighter = 0.55 * shade / (shades - 1) if shades > 1 else 0.0
    return tuple(int(value) for value in np.rint(base + (255.0 - base) * lighter))


def _style(recording: rr.RecordingStream, entity: str, color, name: str) -> None:
    rr.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[1.5]), static=True, recording=recording)


def log_time_series(recording: rr.RecordingStream, label: str, result: Result, run: int = 0) -> None:
    """Wheel and body quantities of one run, as ``.../<label>`` series (the label escaped as one path part: it
    may hold spaces and commas, "full, rigid cab"), in the run's colour (``series_color``: the ``run``-th)."""
    index = _time_index(result)
    part = rr.escape_entity_path_part(label)
    for shade, (wheel, series) in enumerate(result.wheels.items()):
        color = series_color(run, shade, len(result.wheels))
        for name in ("normal_force_n", "vertical_force_n", "sinkage_m", "surface_m", "ground_m", *ALONG_TRACK_COLUMNS):
            if name not in series:
                continue
            entity = f"wheels/{wheel}/{name}/{part}"
            _style(recording, entity, color, f"{wheel.replace('_', ' ')}, {label}")
            columns = rr.Scalars.columns(scalars=series[name])
            rr.send_columns(entity, indexes=index, columns=columns, recording=recording)
    body = body_series(result)
    accelerations = [name for name in body if "accel" in name]
    for name, values in body.items():
        shade = accelerations.index(name) if name in accelerations else 0
        entity = f"body/{name}/{part}"
        color = series_color(run, shade, len(accelerations) if name in accelerations else 1)
        _style(recording, entity, color, f"{_BODY_NAMES.get(name, name)}, {label}")
        rr.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values), recording=recording)


def log_profiles(recording: rr.RecordingStream, result: Result) -> None:
    """Ground, virgin snow and each wheel's rut along x, indexed by position."""
    for wheel, series in result.wheels.items():
        ahead = series["x_m"] >= 0.0
        position_mm = np.round(series["x_m"][ahead] * 1e3).astype(np.int64)
        nanoseconds = np.round(result.time_s[ahead] * 1e9).astype("timedelta64[ns]")
        index = [rr.TimeColumn("time", duration=nanoseconds), rr.TimeColumn("distance_mm", sequence=position_mm)]
        lines = {f"{wheel}_rut_m": series["surface_m"][ahead]}
        if wheel == next(iter(result.wheels)):
            lines["ground_m"] = series["ground_m"][ahead]
            lines["virgin_snow_m"] = result.scenario.snow_top_m(series["x_m"][ahead])
            lines |= {f"surfaces/{name}": top for name, top in snow_surfaces(result, series["x_m"][ahead]).items()}
        for name, values in lines.items():
            color = PROFILE_COLORS.get(name.removeprefix("surfaces/").removesuffix("_rut_m"), RUN_COLORS[0])
            label = name.removeprefix("surfaces/").removesuffix("_m").replace("_", " ")
            _style(recording, f"profile/{name}", color, label)
            rr.send_columns(
                f"profile/{name}", indexes=index, columns=rr.Scalars.columns(scalars=values), recording=recording
            )


def snow_surfaces(result: Result, x_m: np.ndarray) -> dict[str, np.ndarray]:
    """``<surface>_snow_m``: the virgin snow surface over the ground at ``x_m`` that each reading of the snow over
    an obstacle (``Scenario.snow_surface``) gives for the run's cover, m; none for bare ground or surveyed snow."""
    scenario = result.scenario
    if scenario.snow.is_bare or scenario.surveys_snow:
        return {}
    surfaces = {}
    for surface in SNOW_SURFACES:
        try:
            reading = dataclasses.replace(scenario, snow_surface=surface)
        except ParameterError:  # a reading this run's profile mode refuses (deposited under the report's chord)
            continue
        surfaces[f"{surface}_snow_m"] = reading.snow_top_m(x_m)
    return surfaces


def _strip_mesh(x_m: np.ndarray, z_m: np.ndarray, half_width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A strip of quads along x at heights z, across y: (vertices, triangles)."""
    count = x_m.size
    vertices = np.concatenate(
        [
            np.column_stack([x_m, np.full(count, -half_width_m), z_m]),
            np.column_stack([x_m, np.full(count, half_width_m), z_m]),
        ]
    )
    i = np.arange(count - 1)
    triangles = np.concatenate(
        [np.column_stack([i, i + 1, count + i]), np.column_stack([i + 1, count + i + 1, count + i])]
    )
    return vertices, triangles


def snow_field_decimation(nx: int, ny: int) -> tuple[int, int]:
    """Block size (along x, across y) in nodes of the height map of an ``nx`` by ``ny`` grid.

    The smallest blocks that keep the vertices within ``SNOW_FIELD_MAX_VERTICES``:
    ``ceil(nx / 200)`` by ``ceil(ny / 60)`` nodes (1 by 1, no decimation, for a small grid).
    """
    most_x, most_y = SNOW_FIELD_MAX_VERTICES
    return math.ceil(nx / most_x), math.ceil(ny / most_y)


def deepest_nodes(depth_m: np.ndarray, block: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The grid node of each block where the rut is deepest: (rows, columns), each of shape (by, bx).

    ``depth_m`` (ny, nx) is cut into blocks of ``block = (kx, ky)`` nodes (along x,
    across y; the last ones shorter when k does not divide the grid); a tie goes
    to the block's first node in row order, so unpressed snow keeps each block's first node.
    """
    kx, ky = block
    ny, nx = depth_m.shape
    by, bx = -(-ny // ky), -(-nx // kx)
    padded = np.full((by * ky, bx * kx), -np.inf)  # padding is never the deepest: every block has a node
    padded[:ny, :nx] = depth_m
    local = padded.reshape(by, ky, bx, kx).transpose(0, 2, 1, 3).reshape(by, bx, ky * kx).argmax(axis=2)
    rows = np.arange(by)[:, None] * ky + local // kx
    columns = np.arange(bx)[None, :] * kx + local % kx
    return rows, columns


def grid_triangles(by: int, bx: int) -> np.ndarray:
    """Triangles (2 (by - 1) (bx - 1), 3) of a grid of by x bx vertices numbered row by row."""
    v = np.arange(by * bx).reshape(by, bx)
    corner, right, up, diagonal = v[:-1, :-1], v[:-1, 1:], v[1:, :-1], v[1:, 1:]
    return np.concatenate(
        [
            np.column_stack([corner.ravel(), right.ravel(), diagonal.ravel()]),
            np.column_stack([corner.ravel(), diagonal.ravel(), up.ravel()]),
        ]
    )


def rut_colors(depth_m: np.ndarray, scale_m: float) -> np.ndarray:
    """RGB (..., 3) uint8 of rut depths: ``RUT_COLOR_STOPS`` over depth / scale, clipped to [0, 1]."""
    fraction = np.clip(np.asarray(depth_m) / scale_m, 0.0, 1.0)
    stops = np.array([stop for stop, _ in RUT_COLOR_STOPS])
    colors = np.array([color for _, color in RUT_COLOR_STOPS], dtype=float)
    channels = [np.interp(fraction, stops, colors[:, c]) for c in range(3)]
    return np.round(np.stack(channels, axis=-1)).astype(np.uint8)


def log_snow_field(recording: rr.RecordingStream, frames: SnowFieldFrames, result: Result | None = None) -> None:
    """The snow surface of a 2-D field as a height map ``world/snow_field``, one mesh per frame.

    Each frame is logged at its time on ``time``; with the ``result`` of its run also
    on ``distance_mm``, at the front wheel's position then (interpolated in time), so
    the field shows and its ruts grow on either timeline. The triangles are logged
    once (static) and each frame updates only the vertex positions and colours.

    Decimation: a grid larger than ``SNOW_FIELD_MAX_VERTICES`` is cut into blocks of
    ``snow_field_decimation`` nodes, and each vertex is the node of its block where
    the rut (initial minus current level) is deepest at that frame, at its own x, y
    and level: a rut one node wide, which every k-th node would miss, keeps its
    full depth. Vertices therefore move within their block from frame to frame.

    Colour: ``rut_colors`` of the rut depth, white for virgin snow to dark blue at the
    colour scale, the deepest rut any vertex shows in the recording (at least
    ``RUT_COLOR_MIN_SCALE_M``), logged beside the mesh as ``rut_color_scale_m``.
    """
    ny, nx = frames.initial_level_m.shape
    block = snow_field_decimation(nx, ny)
    rows_columns = [deepest_nodes(frames.initial_level_m - level, block) for level in frames.level_m]
    by, bx = -(-ny // block[1]), -(-nx // block[0])
    depth = np.array(
        [frames.initial_level_m[r, c] - level[r, c] for (r, c), level in zip(rows_columns, frames.level_m, strict=True)]
    ).reshape(-1, by * bx)
    scale_m = max(float(depth.max(initial=0.0)), RUT_COLOR_MIN_SCALE_M)
    rr.log(
        "world/snow_field",
        rr.Mesh3D.from_fields(triangle_indices=grid_triangles(by, bx)),
        rr.AnyValues(rut_color_scale_m=scale_m),
        static=True,
        recording=recording,
    )
    if frames.time_s.size == 0:
        return
    positions = np.concatenate(
        [
            np.column_stack([frames.x_m[c].ravel(), frames.y_m[r].ravel(), level[r, c].ravel()])
            for (r, c), level in zip(rows_columns, frames.level_m, strict=True)
        ]
    )
    nanoseconds = np.round(frames.time_s * 1e9).astype("timedelta64[ns]")
    index = [rr.TimeColumn("time", duration=nanoseconds)]
    if result is not None:
        distance_mm = np.round(np.interp(frames.time_s, result.time_s, result.x_m) * 1e3).astype(np.int64)
        index.append(rr.TimeColumn("distance_mm", sequence=distance_mm))
    columns = rr.Mesh3D.columns(vertex_positions=positions, vertex_colors=rut_colors(depth.ravel(), scale_m))
    rr.send_columns(
        "world/snow_field",
        indexes=index,
        columns=columns.partition(np.full(frames.time_s.size, by * bx)),
        recording=recording,
    )


def log_scene_3d(recording: rr.RecordingStream, result: Result) -> None:
    """Static ground and bump meshes; the snow (the run's field, else virgin snow and final ruts); the vehicle."""
    scenario = result.scenario
    series = result.wheels
    start = min(s["x_m"][0] for s in series.values()) - 1.0
    end = float(result.x_m[-1]) + 1.0
    if result.snow_field is not None:  # ground under the whole field, whose ruts begin behind the rear wheel
        start = min(start, float(result.snow_field.x_m[0]))
        end = max(end, float(result.snow_field.x_m[-1]))
    vertices, triangles = _strip_mesh(np.array([start, end]), np.zeros(2), LANE_HALF_WIDTH_M + 1.0)
    rr.log(
        "world/ground",
        rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, albedo_factor=GROUND_ALBEDO),
        static=True,
        recording=recording,
    )
    if isinstance(scenario.ground, CircularBump):
        bump, across_m = scenario.ground, 0.0
        if scenario.obstacle_side != "both":  # under one track only: the lane's half on that side (Scenario.at_y)
            bump = dataclasses.replace(bump, length_m=LANE_HALF_WIDTH_M)
            across_m = LANE_HALF_WIDTH_M / 2 if scenario.obstacle_side == "left" else -LANE_HALF_WIDTH_M / 2
        mesh = bump_mesh(bump)
        rr.log(
            "world/bump",
            rr.Mesh3D(
                vertex_positions=mesh.vertices + np.array([bump.centre_m, across_m, 0.0]),
                triangle_indices=mesh.faces,
                albedo_factor=[230, 200, 30],
            ),
            static=True,
            recording=recording,
        )
    if result.snow_field is not None:
        log_snow_field(recording, result.snow_field, result)
    elif not scenario.snow.is_bare:
        x = np.linspace(start, end, max(int((end - start) / 0.02), 2))
        snow_z = scenario.snow_top_m(x)
        vertices, triangles = _strip_mesh(x, snow_z, LANE_HALF_WIDTH_M)
        rr.log(
            "world/snow",
            rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles, albedo_factor=SNOW_ALBEDO),
            static=True,
            recording=recording,
        )
        for wheel, values in series.items():
            vertices, triangles = _strip_mesh(
                values["x_m"], values["surface_m"] + 1e-3, scenario.corner.tire_width_m / 2
            )
            vertices[:, 1] += wheel_y_m(wheel)
            rr.log(
                f"world/rut/{wheel}",
                rr.Mesh3D(
                    vertex_positions=vertices, triangle_indices=triangles, albedo_factor=PROFILE_COLORS.get(wheel)
                ),
                static=True,
                recording=recording,
            )

    stride = max(1, round(1.0 / (FRAMES_PER_SECOND_3D * scenario.dt_s)))
    rows = np.arange(0, result.time_s.size, stride)
    index = _time_index(result, rows)
    corner = scenario.corner
    body = body_series(result)
    pitch = body.get("pitch_rad", np.zeros_like(result.time_s))[rows]
    roll = body.get("roll_rad", np.zeros_like(result.time_s))[rows]
    if len(result.wheels) > 1:
        cg_behind = HalfCar.from_front_corner(corner).cg_behind_front_axle_m
        body_size = [4.7, 2.2 if len(result.wheels) == 4 else 0.6, 0.4]
    else:
        cg_behind, body_size = 0.0, [1.0, 0.6, 0.3]
    rr.log(
        "world/body",
        rr.Boxes3D(half_sizes=[[s / 2 for s in body_size]], colors=[[115, 128, 90]]),
        static=True,
        recording=recording,
    )
    rr.send_columns(
        "world/body",
        indexes=index,
        columns=rr.Transform3D.columns(
            translation=np.column_stack([result.x_m[rows] - cg_behind, np.zeros(rows.size), body["z_m"][rows]]),
            quaternion=_pitch_then_roll(pitch, roll),
        ),
        recording=recording,
    )
    rolling_radius = corner.tire_radius_m - corner.static_tire_deflection_m
    for wheel, values in series.items():
        path = f"world/{wheel}_wheel"
        rr.log(
            path,
            rr.Cylinders3D(
                lengths=[corner.tire_width_m],
                radii=[corner.tire_radius_m],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[1, 0, 0], degrees=90)],
                colors=[[25, 25, 25]],
            ),
            static=True,
            recording=recording,
        )
        spin = values["x_m"][rows] / rolling_radius
        rr.send_columns(
            path,
            indexes=index,
            columns=rr.Transform3D.columns(
                translation=np.column_stack(
                    [values["x_m"][rows], np.full(rows.size, wheel_y_m(wheel)), values["wheel_z_m"][rows]]
                ),
                rotation_axis_angle=[
                    rr.RotationAxisAngle(axis=[0, 1, 0], radians=float(a % (2 * math.pi))) for a in spin
                ],
            ),
            recording=recording,
        )


def wheel_y_m(wheel: str) -> float:
    """Where a wheel runs across the lane, m: the full car's left (+y) and right tracks, the centre otherwise."""
    half_track = HMMWV_TRACK_WIDTH_M / 2
    return half_track if "left" in wheel else -half_track if "right" in wheel else 0.0


def _pitch_then_roll(pitch_rad: np.ndarray, roll_rad: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) of the body: pitch about y, then roll about its own x (the joints' order)."""
    cp, sp, cr, sr = np.cos(pitch_rad / 2), np.sin(pitch_rad / 2), np.cos(roll_rad / 2), np.sin(roll_rad / 2)
    return np.column_stack([cp * sr, sp * cr, -sp * sr, cp * cr])


def blueprint(
    wheels: Sequence[str] = ("front",),
    speed_mps: float | None = None,
    along_track: bool = False,
    body: Sequence[str] = (),
) -> rrb.Blueprint:
    """The series stacked full width on the left, the rut profile and the 3D view on the right; every plot
    shows the whole run (not a window round the cursor), which opens at the start along ``distance_mm``.

    ``wheels`` and ``body`` name the runs' wheels and body series (``Result.wheels``, ``Result.body``).
    ``speed_mps`` sets the playback rate (mm per second) so the vehicle moves at its speed.
    ``along_track``: the runs have forces along the track (MuJoCo models): their
    longitudinal forces and the speed go beside the normal forces.
    """
    whole_run = rrb.TimeAxis(
        view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    )

    def plot(name: str, origin: str, contents=None) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            name=name,
            origin=origin,
            contents=contents or "$origin/**",
            axis_x=whole_run,
            plot_legend=rrb.PlotLegend(corner="RightBottom"),
        )

    # The analytic quarter-car logs body/accel_mps2 beside a half-car's seat and CG (and the full car's cab).
    accel = ["body/accel_seat_mps2/**", "body/accel_cg_mps2/**", "body/accel_mps2/**", "body/cab_accel_mps2/**"]
    # Entity filters take no wildcard inside a path: list each wheel.
    left = [
        plot("Normal force (N)", "wheels", [f"wheels/{w}/normal_force_n/**" for w in wheels]),
        plot("Body acceleration (m/s^2)", "body", accel),
        plot("Sinkage (m)", "wheels", [f"wheels/{w}/sinkage_m/**" for w in wheels]),
    ]
    if along_track:
        left.insert(
            1, plot("Longitudinal force (N)", "wheels", [f"wheels/{w}/longitudinal_force_n/**" for w in wheels])
        )
    motion = [plot("Speed (m/s)", "body/speed_mps")] if along_track else []
    motion += [
        plot(f"{label} (rad)", f"body/{name}")
        for name, label in (("pitch_rad", "Pitch"), ("roll_rad", "Roll"))
        if name in body
    ]
    if motion:
        left.append(rrb.Tabs(*motion))
    right = rrb.Vertical(
        plot("Rut profile along the track (m)", "profile"),
        rrb.Spatial3DView(name="3D", origin="world", background=BACKGROUND_3D),
    )
    fps = None if speed_mps is None else speed_mps * 1e3
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left), right, column_shares=[3, 2]),
        rrb.TimePanel(timeline="distance_mm", fps=fps, play_state="paused"),
        collapse_panels=False,
    )


def recording_id(path: str | os.PathLike) -> str:
    """A recording id of this output file: stable across reruns, distinct between files."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, Path(path).resolve().as_uri()))


def _check_finite(runs: Mapping[str, Result]) -> None:
    for label, result in runs.items():
        field = result.snow_field
        arrays = (
            {} if field is None else {f"snow_field.{f.name}": getattr(field, f.name) for f in dataclasses.fields(field)}
        )
        for name, values in {**result.body, **result.front, **arrays}.items():
            if not np.all(np.isfinite(values)):
                raise ValueError(f"refusing to record non-finite {name} of run {label}")


def _log_runs(recording: rr.RecordingStream, runs: Mapping[str, Result], main: Result) -> None:
    for run, (label, result) in enumerate(runs.items()):
        log_time_series(recording, label, result, run)
    log_profiles(recording, main)
    log_scene_3d(recording, main)


def _blueprint_of(main: Result) -> rrb.Blueprint:
    along_track = "longitudinal_force_n" in main.front
    return blueprint(list(main.wheels), main.scenario.speed_mps, along_track, list(main.body))


def save_recording(path: str | os.PathLike, runs: Mapping[str, Result], scene_run: str | None = None) -> None:
    """Write runs (``label -> result``) to an .rrd file, whole or not at all.

    The 3D scene and rut profiles come from ``scene_run`` (default: the first run).
    """
    main = runs[scene_run or next(iter(runs))]
    _check_finite(runs)
    recording = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id(path))
    with atomic_path(path) as temporary:
        recording.save(temporary, default_blueprint=_blueprint_of(main))
        _log_runs(recording, runs, main)
        recording.disconnect()


def viewer_path() -> str | None:
    """The rerun viewer of this environment: the ``rerun`` command installed beside this Python (a venv's,
    found whether or not it is activated), else the one on PATH; None if there is none."""
    import shutil
    import sys

    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() and os.access(beside, os.X_OK) else shutil.which("rerun")


def check_viewer(option: str) -> str:
    """The viewer ``--spawn`` starts, or a one-line ``ParameterError`` saying what to do (before any work)."""
    viewer = viewer_path()
    if viewer is None:
        raise ParameterError(
            option, True, "a rerun viewer in this environment (pip install rerun-sdk), or write --rrd FILE.rrd"
        )
    return viewer


class ViewerUnavailable(RuntimeError):
    """The rerun viewer ``--spawn`` started could not be reached (no display, say); the run's results stand."""


def spawn_recording(runs: Mapping[str, Result], scene_run: str | None = None) -> None:
    """Stream runs to a rerun viewer started for them (rerun's ``--spawn`` convention): this environment's
    (``viewer_path``); ``ViewerUnavailable`` where it does not come up."""
    main = runs[scene_run or next(iter(runs))]
    _check_finite(runs)
    recording = rr.RecordingStream(APPLICATION_ID)
    try:
        rr.spawn(executable_path=check_viewer("spawn"), default_blueprint=_blueprint_of(main), recording=recording)
    except RuntimeError as error:
        raise ViewerUnavailable(_first_line(error)) from None
    _log_runs(recording, runs, main)
    try:
        recording.flush()
    except RuntimeError as error:  # rerun connects lazily: an absent viewer shows here
        raise ViewerUnavailable(_first_line(error)) from None


def _first_line(error: Exception) -> str:
    return (str(error).strip().splitlines() or [type(error).__name__])[0]
