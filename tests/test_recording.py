"""Recordings read back hold exactly what was simulated."""

import dataclasses

import numpy as np
import pytest
import rerun.chunk as rc

from snowcontact import Result, SnowCover, SnowFieldFrames, obstacle_scenario, simulate, vehicle
from snowcontact.cli import main
from snowcontact.recording import (
    LANE_HALF_WIDTH_M,
    RUN_COLORS,
    RUT_COLOR_STOPS,
    deepest_nodes,
    recording_id,
    rut_colors,
    save_recording,
    snow_field_decimation,
)
from snowcontact.tire import VehicleSetup

REPORT = VehicleSetup.as_in_report()
"""The report's tyre and drive: these tests check the report's model in MuJoCo."""


def _read_series(path) -> dict[str, dict[str, np.ndarray]]:
    """entity path -> {scalars, time_ns, distance_mm} from a recording, concatenated over chunks."""
    found: dict[str, dict[str, list]] = {}
    for chunk in rc.RrdReader(path).store().stream():
        table = chunk.to_record_batch().to_pydict()
        if "Scalars:scalars" not in table:
            continue
        entry = found.setdefault(chunk.entity_path, {"scalars": [], "time_ns": [], "distance_mm": []})
        entry["scalars"] += [v[0] for v in table["Scalars:scalars"]]
        entry["time_ns"] += [t // np.timedelta64(1, "ns") if hasattr(t, "dtype") else t for t in table["time"]]
        entry["distance_mm"] += table["distance_mm"]
    return {path: {k: np.array(v) for k, v in entry.items()} for path, entry in found.items()}


@pytest.fixture(scope="module")
def half_car_recording(tmp_path_factory):
    scenario = obstacle_scenario(
        vehicle("hmmwv"), "bump1", snow=SnowCover(0.145, 0.25, memory="plastic"), run_up_m=1.0, run_out_m=1.0
    )
    runs = {"mujoco": simulate(scenario, "half-mujoco", setup=REPORT), "analytic": simulate(scenario)}
    path = tmp_path_factory.mktemp("rrd") / "half.rrd"
    save_recording(path, runs)
    return path, runs


def test_recording_holds_the_simulated_arrays_on_both_timelines(half_car_recording):
    path, runs = half_car_recording
    series = _read_series(path)
    half, analytic = runs["mujoco"], runs["analytic"]
    checks = {
        "/wheels/front/normal_force_n/mujoco": (half.wheels["front"]["normal_force_n"], half),
        "/wheels/rear/normal_force_n/mujoco": (half.wheels["rear"]["normal_force_n"], half),
        "/body/accel_seat_mps2/mujoco": (half.body["body_accel_seat_mps2"], half),
        "/body/accel_cg_mps2/mujoco": (half.body["body_accel_cg_mps2"], half),
        "/wheels/front/normal_force_n/analytic": (analytic.front["normal_force_n"], analytic),
        "/body/accel_mps2/analytic": (analytic.body["body_accel_mps2"], analytic),
    }
    for entity, (expected, result) in checks.items():
        logged = series[entity]
        order = np.argsort(logged["time_ns"], kind="stable")
        np.testing.assert_array_equal(logged["scalars"][order], expected, err_msg=entity)
        time_ns = np.array([int(t.total_seconds() * 1e6) * 1000 for t in logged["time_ns"][order]])
        np.testing.assert_allclose(time_ns, result.time_s * 1e9, atol=1e3)
        np.testing.assert_array_equal(logged["distance_mm"][order], np.round(result.x_m * 1e3).astype(int))
    assert {"/profile/ground_m", "/profile/virgin_snow_m", "/profile/front_rut_m", "/profile/rear_rut_m"} <= set(series)
    # The three readings of the snow over the bump beside the run's own (uniform): each the scenario's surface.
    x_m = half.wheels["front"]["x_m"]
    for surface in ("uniform", "deposited", "level"):
        logged = series[f"/profile/surfaces/{surface}_snow_m"]
        reading = dataclasses.replace(half.scenario, snow_surface=surface)
        np.testing.assert_array_equal(logged["scalars"], reading.snow_top_m(x_m[x_m >= 0.0]), err_msg=surface)
    np.testing.assert_array_equal(
        series["/profile/virgin_snow_m"]["scalars"], series["/profile/surfaces/uniform_snow_m"]["scalars"]
    )
    np.testing.assert_array_equal(
        np.sort(series["/wheels/front/longitudinal_force_n/mujoco"]["scalars"]),
        np.sort(half.wheels["front"]["longitudinal_force_n"]),
    )


def test_recording_carries_a_blueprint_and_3d_scene(half_car_recording):
    path, _ = half_car_recording
    reader = rc.RrdReader(path)
    assert len(reader.blueprints()) == 1
    blueprint_entities = {chunk.entity_path for chunk in reader.store(store=reader.blueprints()[0]).stream()}
    views = [e for e in blueprint_entities if e.startswith("/view/") and e.count("/") == 2]
    assert len(views) == 8  # normal and longitudinal force, speed, acceleration, sinkage, pitch, rut profile, 3D
    assert "/viewport" in blueprint_entities
    entities = {chunk.entity_path for chunk in reader.store().stream()}
    assert {"/world/ground", "/world/bump", "/world/snow", "/world/body", "/world/front_wheel"} <= entities


def _static_values(path, store=None) -> dict[str, dict[str, list]]:
    """entity path -> {column: its values} of a recording's (or its blueprint's) chunks, time columns left out."""
    reader = rc.RrdReader(path)
    found: dict[str, dict[str, list]] = {}
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        columns = found.setdefault(chunk.entity_path, {})
        for name in batch.schema.names:
            if name in ("rerun.controls.RowId", "log_time", "time", "distance_mm", "blueprint"):
                continue
            columns.setdefault(name, []).extend(batch.column(name).to_pylist())
    return found


def _rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's colour as 0xRRGGBBAA."""
    return (packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255


def _luminance(rgb) -> float:
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]


def test_one_colour_per_run_in_every_panel_and_one_per_profile_line(half_car_recording):
    """Each run (here the half-car and the analytic quarter-car) has its colour in every panel, its wheels and
    body series in shades of it, named in the legend; no two runs share a colour, nor two profile lines."""
    path, runs = half_car_recording
    values = _static_values(path)
    colors = {
        entity: _rgb(columns["SeriesLines:colors"][0][0])
        for entity, columns in values.items()
        if "SeriesLines:colors" in columns
    }
    by_run = {label: {c for e, c in colors.items() if e.endswith("/" + label)} for label in runs}
    assert by_run["mujoco"] and by_run["analytic"] and not by_run["mujoco"] & by_run["analytic"]
    assert colors["/wheels/front/normal_force_n/mujoco"] == colors["/wheels/front/sinkage_m/mujoco"]
    assert colors["/wheels/front/normal_force_n/mujoco"] != colors["/wheels/rear/normal_force_n/mujoco"]
    assert colors["/body/accel_seat_mps2/mujoco"] != colors["/body/accel_cg_mps2/mujoco"]
    for run, label in enumerate(runs):  # the shades of the run's own colour: lighter, never another hue
        base = np.array(RUN_COLORS[run], dtype=float)
        widest = np.argmax(255.0 - base)
        for color in by_run[label]:
            lighter = (color[widest] - base[widest]) / (255.0 - base[widest])
            assert 0.0 <= lighter <= 0.56, (label, color)
            np.testing.assert_allclose(color, base + (255.0 - base) * lighter, atol=1.0)
    profile = [colors[e] for e in colors if e.startswith("/profile/")]
    assert len(profile) == 7 and len(set(profile)) == 7  # ground, virgin snow, front and rear rut, three readings
    assert values["/wheels/front/normal_force_n/mujoco"]["SeriesLines:names"] == [["front, mujoco"]]


def test_plots_show_the_whole_run_and_playback_starts_paused_at_the_start(half_car_recording):
    """Every time series view spans the whole run (not a window round the cursor), the series stack full width
    (no three plots in a row), the time panel is paused, and the 3D view's background is dark enough for the
    white snow and the grey ground to stand out."""
    import rerun.blueprint as rrb

    path, _ = half_car_recording
    reader = rc.RrdReader(path)
    blueprint = _static_values(path, store=reader.blueprints()[0])
    views = {e: c for e, c in blueprint.items() if e.count("/") == 2 and "ViewBlueprint:class_identifier" in c}
    series_views = [e for e, c in views.items() if c["ViewBlueprint:class_identifier"] == [["TimeSeries"]]]
    assert len(series_views) == 7
    for view in series_views:
        assert blueprint[view + "/TimeAxis"]["TimeAxis:view_range"] == [[{"start": None, "end": None}]], view
    rows = [c for c in blueprint.values() if c.get("ContainerBlueprint:container_kind") == [[2]]]  # horizontal
    assert all(len(c["ContainerBlueprint:contents"][0]) <= 2 for c in rows)
    paused = rrb.components.PlayState.Paused.value
    assert blueprint["/time_panel"]["TimePanelBlueprint:play_state"] == [[paused]]
    (three_d,) = [e for e, c in views.items() if c["ViewBlueprint:class_identifier"] == [["3D"]]]
    background = _rgb(blueprint[three_d + "/Background"]["Background:color"][0][0])
    scene = _static_values(path)
    snow = scene["/world/snow"]["Mesh3D:albedo_factor"][0][0]
    ground = scene["/world/ground"]["Mesh3D:albedo_factor"][0][0]
    assert _luminance(_rgb(snow)) - _luminance(background) > 150
    assert _luminance(_rgb(ground)) - _luminance(background) > 40


def test_a_bump_under_one_track_is_drawn_on_its_side(tmp_path, half_car_recording):
    """A bump under the left track (+y) spans the lane's left half only: the right track's rut passes beside it."""
    _, runs = half_car_recording
    result = runs["mujoco"]
    for side, sign in (("left", 1.0), ("right", -1.0), ("both", 0.0)):
        one_sided = dataclasses.replace(result, scenario=dataclasses.replace(result.scenario, obstacle_side=side))
        path = tmp_path / f"{side}.rrd"
        save_recording(path, {"mujoco": one_sided})
        y = np.array(_static_values(path)["/world/bump"]["Mesh3D:vertex_positions"][0])[:, 1]
        if sign == 0.0:
            assert y.min() < -1.0 and y.max() > 1.0
        else:
            assert np.all(sign * y >= -1e-9) and np.max(sign * y) == pytest.approx(LANE_HALF_WIDTH_M)


def test_cli_writes_a_recording_with_the_analytic_beside(tmp_path, capsys):
    path = tmp_path / "run.rrd"
    argv = ["run", "--model", "quarter-mujoco", "--obstacle", "bump2", "--run-up-m", "0.5", "--run-out-m", "0.5"]
    assert main([*argv, "--compare-analytic", "--rrd", str(path)]) == 0
    assert "NRMSE" in capsys.readouterr().out
    series = _read_series(path)
    assert "/wheels/front/normal_force_n/mujoco" in series and "/wheels/front/normal_force_n/analytic" in series
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]


def test_every_time_series_view_shows_logged_entities(half_car_recording):
    """Rerun entity filters take only a trailing /**: an inner * matches nothing (it left views empty)."""
    import rerun.blueprint as rrb

    from snowcontact.recording import blueprint

    path, _ = half_car_recording
    entities = set(_read_series(path))

    def views(container):
        for part in container.contents:
            yield from views(part) if hasattr(part, "contents") and not isinstance(part, rrb.View) else [part]

    half_car = ["front", "rear"]
    for view in views(blueprint(half_car, along_track=True, body=["pitch_rad"]).root_container):
        if not isinstance(view, rrb.TimeSeriesView):
            continue
        filters = view.contents if isinstance(view.contents, list) else [view.contents]
        filters = [f.replace("$origin", view.origin) for f in filters]
        shown = [e for e in entities if any(e.lstrip("/").startswith(f.removesuffix("/**")) for f in filters)]
        assert shown, f"view {view.name!r} with filters {filters} shows nothing"
        assert all("*" not in f.removesuffix("/**") for f in filters), filters


def test_recording_ids_follow_the_file_and_a_rerun_gives_the_same_recording(tmp_path, half_car_recording):
    """`rerun a.rrd b.rrd` shows two recordings, not one merged; saving again gives the same recording.

    Not the same bytes: rerun 0.41 stamps every chunk with a time-based id (TUID) inside
    the SDK, so two saves differ in those ids only; ids, entities and values are compared.
    """
    _, runs = half_car_recording
    first, other = tmp_path / "a.rrd", tmp_path / "b.rrd"
    save_recording(first, runs)
    save_recording(other, runs)
    assert recording_id(first) != recording_id(other)
    assert rc.RrdReader(first).recordings()[0].recording_id == recording_id(first)
    assert rc.RrdReader(other).recordings()[0].recording_id == recording_id(other)
    before = _read_series(first)
    save_recording(first, runs)
    after = _read_series(first)
    assert rc.RrdReader(first).recordings()[0].recording_id == recording_id(first)
    assert before.keys() == after.keys()
    for entity in before:
        for name in ("scalars", "distance_mm"):
            np.testing.assert_array_equal(np.sort(before[entity][name]), np.sort(after[entity][name]))


def test_blueprint_opens_along_distance_at_the_vehicle_speed(half_car_recording):
    from snowcontact.recording import blueprint

    panel = blueprint(["front", "rear"], speed_mps=2.0).time_panel
    assert panel.timeline == "distance_mm" and panel.fps == 2000.0


# The snow field's height map: a hand-made field on a cheap analytic run.

FIELD_NX, FIELD_NY = 1000, 130
"""Decimated to blocks of ceil(1000 / 200) = 5 nodes along x by ceil(130 / 60) = 3 strips: 200 x 44 vertices."""
BAND_ROWS, BAND_DEPTH_M = slice(50, 67), 0.04
"""A tyre-wide rut (17 strips of 2 cm), pressed along x up to the front wheel at each frame."""
GROOVE_COLUMN, GROOVE_ROWS, GROOVE_DEPTH_M = 503, slice(20, 31), 0.07
"""A groove one node wide, from the second frame on: every 5th node (500, 505) would miss it."""


def _groove_field(result) -> SnowFieldFrames:
    x = np.linspace(0.0, float(result.x_m[-1]), FIELD_NX)
    y = (np.arange(FIELD_NY) - (FIELD_NY - 1) / 2) * 0.02
    ground = np.zeros((FIELD_NY, FIELD_NX))
    initial = 0.145 + 0.01 * np.sin(3 * x) + 0.0 * y[:, None]
    time_s = np.array([0.15, 0.3, 0.45])
    levels = []
    for k, t in enumerate(time_s):
        level = initial.copy()
        pressed = x <= np.interp(t, result.time_s, result.x_m)
        level[BAND_ROWS, pressed] -= BAND_DEPTH_M
        if k >= 1:
            level[GROOVE_ROWS, GROOVE_COLUMN] -= GROOVE_DEPTH_M
        levels.append(level)
    return SnowFieldFrames(x, y, ground, initial, time_s, np.array(levels))


def _read_mesh(path, entity: str = "/world/snow_field") -> dict[str, np.ndarray]:
    """The static triangles and each logged frame's times, vertex positions and RGB colours of a mesh entity."""
    found = {"triangles": [], "time_ns": [], "distance_mm": [], "positions": [], "colors": []}
    for chunk in rc.RrdReader(path).store().stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "Mesh3D:triangle_indices" in names:
            assert "time" not in names, "triangles are static"
            found["triangles"] += [np.array(t) for t in batch.column("Mesh3D:triangle_indices").to_pylist()]
        if "Mesh3D:vertex_positions" in names:
            found["time_ns"] += list(batch.column("time").to_numpy().astype("timedelta64[ns]").astype(np.int64))
            found["distance_mm"] += batch.column("distance_mm").to_pylist()
            found["positions"] += [
                np.array(p, dtype=np.float32) for p in batch.column("Mesh3D:vertex_positions").to_pylist()
            ]
            packed = [np.array(c, dtype=np.uint32) for c in batch.column("Mesh3D:vertex_colors").to_pylist()]
            found["colors"] += [np.stack([(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255], axis=1) for c in packed]
    order = np.argsort(found["time_ns"], kind="stable")
    return {
        "triangles": found["triangles"],
        "time_ns": np.array(found["time_ns"])[order],
        "distance_mm": np.array(found["distance_mm"])[order],
        "positions": [found["positions"][i] for i in order],
        "colors": [found["colors"][i] for i in order],
    }


@pytest.fixture(scope="module")
def field_recording(tmp_path_factory):
    scenario = obstacle_scenario(
        vehicle("hmmwv"), "bump2", snow=SnowCover(0.145, 0.25, memory="plastic"), run_up_m=0.5, run_out_m=0.5
    )
    plain = simulate(scenario)
    result = dataclasses.replace(plain, snow_field=_groove_field(plain))
    path = tmp_path_factory.mktemp("rrd") / "field.rrd"
    save_recording(path, {"analytic": result})
    return path, result


def test_the_snow_field_replaces_the_rut_strips_and_logs_one_mesh_per_frame(field_recording):
    path, result = field_recording
    frames = result.snow_field
    entities = {chunk.entity_path for chunk in rc.RrdReader(path).store().stream()}
    assert {"/world/snow_field", "/world/ground", "/world/bump", "/world/body", "/world/front_wheel"} <= entities
    assert not {"/world/snow", "/world/rut/front"} & entities
    mesh = _read_mesh(path)
    assert snow_field_decimation(FIELD_NX, FIELD_NY) == (5, 3)
    by, bx = 44, 200
    assert len(mesh["triangles"]) == 1 and mesh["triangles"][0].shape == (2 * (by - 1) * (bx - 1), 3)
    assert mesh["triangles"][0].max() == by * bx - 1
    np.testing.assert_array_equal(mesh["time_ns"], np.round(frames.time_s * 1e9).astype(np.int64))
    wheel_mm = np.round(np.interp(frames.time_s, result.time_s, result.x_m) * 1e3).astype(np.int64)
    np.testing.assert_array_equal(mesh["distance_mm"], wheel_mm)
    assert all(p.shape == (by * bx, 3) for p in mesh["positions"])


def test_the_last_frame_shows_the_final_level_at_each_blocks_deepest_node(field_recording):
    path, result = field_recording
    frames = result.snow_field
    last = _read_mesh(path)["positions"][-1]
    final_depth = frames.initial_level_m - frames.final_level_m
    column = np.abs(frames.x_m.astype(np.float32)[None, :] - last[:, :1]).argmin(axis=1)
    row = np.abs(frames.y_m.astype(np.float32)[None, :] - last[:, 1:2]).argmin(axis=1)
    np.testing.assert_array_equal(last[:, 2], frames.final_level_m[row, column].astype(np.float32))
    vertex = np.arange(last.shape[0])
    block_row, block_column = vertex // 200, vertex % 200
    np.testing.assert_array_equal(row // 3, block_row)  # each vertex is a node of its own block
    np.testing.assert_array_equal(column // 5, block_column)
    deepest = [
        final_depth[3 * r : 3 * r + 3, 5 * c : 5 * c + 5].max() for r, c in zip(block_row, block_column, strict=True)
    ]
    np.testing.assert_array_equal(final_depth[row, column], deepest)
    groove = (block_row == 8) & (block_column == GROOVE_COLUMN // 5)  # strips 24-26, nodes 500-504
    assert column[groove] == [GROOVE_COLUMN]
    np.testing.assert_allclose(frames.initial_level_m[row, column][groove] - last[groove, 2], GROOVE_DEPTH_M, atol=1e-6)


def test_the_deeper_rut_has_the_darker_colour(field_recording):
    path, _ = field_recording
    mesh = _read_mesh(path)
    colors = mesh["colors"][-1].reshape(44, 200, 3).astype(int)
    virgin, band, groove = colors[0, 10], colors[19, 10], colors[8, GROOVE_COLUMN // 5]  # strips 0-2, 57-59, 24-26
    np.testing.assert_array_equal(virgin, [255, 255, 255])
    np.testing.assert_array_equal(groove, RUT_COLOR_STOPS[-1][1])  # the deepest rut: the scale's end
    assert virgin.sum() > band.sum() > groove.sum()
    np.testing.assert_array_equal(band, rut_colors(BAND_DEPTH_M, GROOVE_DEPTH_M))
    first = mesh["colors"][0].reshape(44, 200, 3)
    np.testing.assert_array_equal(first[8, GROOVE_COLUMN // 5], [255, 255, 255])  # not yet pressed


def test_the_decimation_keeps_a_groove_one_node_wide():
    depth = np.zeros((4, 10))
    depth[1, 7] = 0.02
    depth[2, 1] = 0.01
    rows, columns = deepest_nodes(depth, (5, 2))
    np.testing.assert_array_equal(rows, [[0, 1], [2, 2]])  # virgin blocks keep their first node
    np.testing.assert_array_equal(columns, [[0, 7], [1, 5]])
    rows, columns = deepest_nodes(depth[:3, :9], (5, 2))  # blocks cut short at the grid's end
    np.testing.assert_array_equal(rows, [[0, 1], [2, 2]])
    np.testing.assert_array_equal(columns, [[0, 7], [1, 5]])


def test_a_field_is_recorded_only_finite(tmp_path, field_recording):
    _, result = field_recording
    level = result.snow_field.level_m.copy()
    level[1, 2, 3] = np.nan
    bad = dataclasses.replace(result, snow_field=dataclasses.replace(result.snow_field, level_m=level))
    with pytest.raises(ValueError, match=r"snow_field\.level_m"):
        save_recording(tmp_path / "bad.rrd", {"analytic": bad})
    assert not list(tmp_path.iterdir())


def _small_field(time_s=(0.1, 0.2), nx=4, ny=3) -> SnowFieldFrames:
    initial = np.full((ny, nx), 0.1)
    levels = np.array([initial - 0.01 * (k + 1) for k in range(len(time_s))]).reshape(len(time_s), ny, nx)
    return SnowFieldFrames(np.arange(nx) * 0.002, np.arange(ny) * 0.02, np.zeros((ny, nx)), initial, time_s, levels)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("x_m", np.zeros((4, 1))),
        ("y_m", np.zeros(())),
        ("time_s", np.zeros((2, 1))),
        ("ground_m", np.zeros((4, 3))),
        ("initial_level_m", np.zeros(12)),
        ("level_m", np.zeros((3, 3, 4))),
        ("level_m", np.zeros((2, 4, 3))),
    ],
)
def test_a_snow_field_of_a_bad_shape_names_the_field(name, value):
    good = _small_field()
    with pytest.raises(ValueError, match=rf"SnowFieldFrames\.{name} has shape"):
        dataclasses.replace(good, **{name: value})


def test_a_snow_field_needs_a_grid_and_increasing_times():
    with pytest.raises(ValueError, match="time_s is not strictly increasing"):
        _small_field(time_s=(0.2, 0.2))
    with pytest.raises(ValueError, match="x_m and y_m give a grid of 4 x 1"):
        _small_field(ny=1)
    good = _small_field()
    with pytest.raises(ValueError, match="x_m is not strictly increasing"):
        dataclasses.replace(good, x_m=good.x_m[::-1])
    empty = _small_field(time_s=())
    assert empty.level_m.shape == (0, 3, 4)
    np.testing.assert_array_equal(empty.final_level_m, empty.initial_level_m)


def test_snow_field_parts_concatenate_in_time_order_on_one_grid():
    first, second = _small_field((0.1, 0.2)), _small_field((0.3,))
    whole = SnowFieldFrames.concatenate([first, second])
    np.testing.assert_array_equal(whole.time_s, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(whole.level_m, np.concatenate([first.level_m, second.level_m]))
    np.testing.assert_array_equal(whole.final_level_m, second.level_m[-1])
    assert SnowFieldFrames.concatenate([first]) is first
    with pytest.raises(ValueError, match="not in time order"):
        SnowFieldFrames.concatenate([second, first])
    with pytest.raises(ValueError, match="parts' x_m differ"):
        SnowFieldFrames.concatenate([first, dataclasses.replace(second, x_m=second.x_m + 1.0)])
    with pytest.raises(ValueError, match="parts' initial_level_m differ"):
        SnowFieldFrames.concatenate([first, dataclasses.replace(second, initial_level_m=second.initial_level_m + 0.1)])
    with pytest.raises(ValueError, match="at least one part"):
        SnowFieldFrames.concatenate([])


def _rows(result: Result, rows: slice, snow_field: SnowFieldFrames | None) -> Result:
    """Rows of a result as one block of a streamed run, carrying the frames taken during it."""
    wheels = {w: {n: v[rows] for n, v in s.items()} for w, s in result.wheels.items()}
    body = {n: v[rows] for n, v in result.body.items()}
    return Result(
        result.model, result.time_s[rows], result.x_m[rows], wheels, body, result.scenario, snow_field=snow_field
    )


def test_result_concatenate_keeps_the_frames_of_the_blocks_that_have_them(field_recording):
    _, result = field_recording
    run = dataclasses.replace(result, snow_field=None)
    first, last = _small_field((0.1, 0.2)), _small_field((0.5,))
    blocks = [_rows(run, slice(0, 300), first), _rows(run, slice(300, 600), None), _rows(run, slice(600, None), last)]
    joined = Result.concatenate(blocks)
    np.testing.assert_array_equal(joined.time_s, run.time_s)
    np.testing.assert_array_equal(joined.front["normal_force_n"], run.front["normal_force_n"])
    np.testing.assert_array_equal(joined.snow_field.time_s, [0.1, 0.2, 0.5])
    np.testing.assert_array_equal(joined.snow_field.level_m, np.concatenate([first.level_m, last.level_m]))
    assert Result.concatenate([dataclasses.replace(b, snow_field=None) for b in blocks]).snow_field is None
    assert Result.concatenate(blocks[:1]).snow_field is first
    assert Result.concatenate(blocks[1:2]).snow_field is None


def test_the_ground_lies_under_every_rut_and_the_whole_snow_field(tmp_path, field_recording, half_car_recording):
    """The ground strip reaches from behind the rearmost wheel's start to past the front wheel's end, and under a
    snow field that begins a few metres behind the wheels (a lane field starts behind the rear wheel)."""
    _, half_runs = half_car_recording
    ground = np.array(_static_values(half_car_recording[0])["/world/ground"]["Mesh3D:vertex_positions"][0])
    for wheel in half_runs["mujoco"].wheels.values():
        assert ground[:, 0].min() <= wheel["x_m"].min() and ground[:, 0].max() >= wheel["x_m"].max()
    _, result = field_recording
    frames = dataclasses.replace(result.snow_field, x_m=result.snow_field.x_m - 3.0)
    path = tmp_path / "behind.rrd"
    save_recording(path, {"analytic": dataclasses.replace(result, snow_field=frames)})
    ground = np.array(_static_values(path)["/world/ground"]["Mesh3D:vertex_positions"][0])
    assert ground[:, 0].min() <= frames.x_m[0] and ground[:, 0].max() >= frames.x_m[-1]


def test_profile_colours_are_apart_from_the_runs_colours():
    from snowcontact.recording import PROFILE_COLORS

    runs = np.array(RUN_COLORS, dtype=float)
    for name, color in PROFILE_COLORS.items():
        assert np.min(np.linalg.norm(runs - np.array(color), axis=1)) > 50, name


@pytest.mark.parametrize("model", ["quarter-mujoco", "half-mujoco"])
def test_a_recorded_run_on_its_lane_field_records_what_the_run_on_its_ruts_does(model):
    """A recording runs a plastic run on a lane snow field (``runs.recorded_run``) to show it: every output is the
    unrecorded run's. The square-root rays' compaction is read from the snow at their leading loaded column, pressed
    by the wheels ahead and by this wheel where that column falls back over snow it passed (climbing bump 1's
    face): as each strip of the field, so as the rut (it read the ruts met there and gave up to 130 N more)."""
    from snowcontact.runs import lane_field

    scenario = obstacle_scenario(
        vehicle("hmmwv"), "bump1", snow=SnowCover(0.145, memory="plastic"), run_up_m=0.5, run_out_m=0.5
    )
    on_ruts = simulate(scenario, model)
    on_field = simulate(scenario, model, field=lane_field(scenario, model))
    for wheel in on_ruts.wheels:
        for name in ("normal_force_n", "sinkage_m", "motion_resistance_n", "drive_torque_nm"):
            reference = on_ruts.wheels[wheel][name]
            np.testing.assert_allclose(on_field.wheels[wheel][name], reference, rtol=0, atol=1e-9 * np.ptp(reference))
        resistance = on_ruts.wheels[wheel]["motion_resistance_n"]
        assert np.ptp(resistance) > 50.0  # the bump moves it
