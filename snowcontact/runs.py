"""One way through the code: ``resolve_run`` checks a run once, ``simulate`` runs it on any model.

``resolve_run`` turns what a caller gives (a scenario, a model name, a ground contact, a setup or None for the
model's default, and what the run meets: an old rut or a snow field) into a ``ResolvedRun``: the final scenario
as the tyre meets it, the model's ``MODELS`` entry, the setup, every check made. Everything after it trusts
it: the model's entry runs its blocks (``Model.blocks``). ``simulate`` holds the run whole and returns one
``Result`` whichever model made it; ``simulate_blocks`` gives the same run block by block, for routes of any
length in constant memory; ``simulate_passes`` runs vehicles one after the other over the same snow.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from snowcontact.errors import ParameterError, check_choice, check_finite, check_positive, check_type
from snowcontact.models import BACKENDS, Backend, GroundContact, Model, ModelName, model_named
from snowcontact.multibody.track import WINDOW_AHEAD_M
from snowcontact.params import HMMWV_WHEELBASE_M
from snowcontact.result import Result
from snowcontact.scenario import Scenario
from snowcontact.snow import RutMemory, SnowField
from snowcontact.tire import VehicleSetup


@dataclass(frozen=True)
class ResolvedRun:
    """A run with every input final and checked: what a model's blocks are made from. Made by ``resolve_run``
    only (everything after it trusts it).

    Attributes:
        scenario: the run's scenario as its tyre meets it (a radial tyre's rays meet the ground itself: the
            ``point`` profile), its memory budgeted for how its rows are kept (``Scenario.outputs``).
        model: the model's ``MODELS`` entry.
        setup: tyre, force direction and drive.
        ground_contact: ``wong`` or ``native`` (MuJoCo models).
        backend: ``compiled`` or ``python`` (MuJoCo models).
        rut: plastic rut memory to read and press (one, or one per wheel track), or None: a fresh one.
        field: a ``SnowField`` the run meets and presses under its wheel tracks (MuJoCo models), or None.
        lateral_offset_m: where the vehicle's centre line runs on the field, left of its own, m.
        frame_interval_s: on a field, how often its surface is kept (``Result.snow_field``), s, or None.
        window_ahead_m: how far the wheels travel between moves of a long track's window, m.
    """

    scenario: Scenario
    model: Model
    setup: VehicleSetup
    ground_contact: GroundContact
    backend: Backend
    rut: RutMemory | tuple[RutMemory, ...] | None
    field: SnowField | None
    lateral_offset_m: float
    frame_interval_s: float | None
    window_ahead_m: float

    def blocks(self, progress=None) -> Iterator[Result]:
        """The run as consecutive blocks of rows (``Model.blocks``); ``progress(steps_done, steps)`` now and then."""
        return self.model.blocks(self, progress)


def resolve_run(
    scenario: Scenario,
    model: ModelName | str = "quarter",
    ground_contact: GroundContact | str = "wong",
    setup: VehicleSetup | None = None,
    backend: Backend | str = "compiled",
    *,
    rut: RutMemory | Sequence[RutMemory] | None = None,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
    window_ahead_m: float = WINDOW_AHEAD_M,
    held: bool = False,
) -> ResolvedRun:
    """The run of these inputs, checked once and final (``ResolvedRun``).

    ``setup`` None is the model's default for the ground contact (``Model.default_setup``). ``held``: the caller
    keeps the whole run (``simulate``), so its memory is budgeted as held; a model that holds its runs whole
    (``Model.holds_run_whole``) is budgeted so anyway.

    Raises:
        ParameterError: an input the model, the contact or the run cannot have, naming it.
    """
    check_type("scenario", scenario, Scenario, "a Scenario (obstacle_scenario, road_scenario, ...)")
    entry = model_named(model)
    check_choice("backend", backend, BACKENDS)
    setup = entry.default_setup(ground_contact) if setup is None else setup
    if setup.tire_model == "radial" and scenario.profile != "point":  # the rays meet the ground itself
        scenario = dataclasses.replace(scenario, profile="point")
    if scenario.outputs != "held" and (held or entry.holds_run_whole(ground_contact)):
        scenario = dataclasses.replace(scenario, outputs="held")
    entry.check(scenario, ground_contact, setup)
    check_finite("lateral_offset_m", lateral_offset_m)
    check_positive("window_ahead_m", window_ahead_m)
    if not entry.multibody and lateral_offset_m != 0.0:
        raise ParameterError("lateral_offset_m", lateral_offset_m, f"0 for model {entry.name} (no snow field)")
    if rut is not None and not isinstance(rut, RutMemory):
        if not isinstance(rut, Sequence) or not all(isinstance(track_rut, RutMemory) for track_rut in rut):
            raise ParameterError("rut", rut, "a RutMemory, one per wheel track, or None")
        rut = tuple(rut)
        if not entry.multibody or len(rut) != len(entry.tracks):
            tracks = ", ".join(entry.tracks)
            raise ParameterError("rut", f"{len(rut)} ruts", f"one RutMemory, or one per wheel track ({tracks})")
    if field is not None:
        check_type("field", field, SnowField, "a SnowField or None")
        if not entry.multibody:
            raise ParameterError("field", "a snow field", f"None for model {entry.name} (one rut, RutMemory)")
        if rut is not None:
            raise ParameterError("rut", "a rut", "None on a snow field (the field is the snow's memory)")
        if scenario.snow.memory != "plastic":
            raise ParameterError("snow_memory", scenario.snow.memory, "plastic on a snow field")
    if frame_interval_s is not None:
        check_positive("frame_interval_s", frame_interval_s)
        if field is None:
            raise ParameterError("frame_interval_s", frame_interval_s, "None without a snow field")
    return ResolvedRun(
        scenario, entry, setup, ground_contact, backend, rut, field, lateral_offset_m, frame_interval_s, window_ahead_m
    )


def simulate(
    scenario: Scenario,
    model: ModelName | str = "quarter",
    ground_contact: GroundContact | str = "wong",
    rut: RutMemory | Sequence[RutMemory] | None = None,
    backend: Backend | str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    *,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
) -> Result:
    """Run a scenario on a model of ``MODELS``: ``quarter`` (analytic), ``quarter-mujoco``, ``half-mujoco`` or
    ``full-mujoco``, and hold it whole.

    Args:
        ground_contact: MuJoCo models: ``wong`` (the snow law) or ``native``
            (MuJoCo's own contact, bare ground); the analytic model is ``wong``.
        rut: plastic rut memory to read and press (multi-pass runs; the full car takes one per wheel track);
            None makes a fresh one for plastic snow.
        backend: MuJoCo models: ``compiled`` (native contact and step loop) or ``python`` (the reference).
        progress: ``progress(steps_done, steps)``, called now and then on long step loops, or None.
        setup: tyre, force direction and drive; None is the model's default (``Model.default_setup``: the
            report's for the analytic quarter-car and native contact).
        field: MuJoCo models, plastic snow: a ``SnowField`` the run meets and presses under its wheel
            tracks (instead of ``rut``), ``lateral_offset_m`` to the left of the vehicle's centre line.
        frame_interval_s: with a field, keep its surface every so often (``Result.snow_field``), s.

    Raises:
        ParameterError: an input the model or the run cannot have.
        SimulationDiverged: the run left the physically possible states (when and why).
    """
    run = resolve_run(
        scenario,
        model,
        ground_contact,
        setup,
        backend,
        rut=rut,
        field=field,
        lateral_offset_m=lateral_offset_m,
        frame_interval_s=frame_interval_s,
        held=True,
    )
    return Result.concatenate(list(run.blocks(progress)))


def simulate_blocks(
    scenario: Scenario,
    model: ModelName | str = "quarter",
    ground_contact: GroundContact | str = "wong",
    rut: RutMemory | Sequence[RutMemory] | None = None,
    backend: Backend | str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    *,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
) -> Iterator[Result]:
    """``simulate``'s run as consecutive blocks of rows, each a ``Result``: the MuJoCo models' in memory that
    does not grow with the run, the analytic quarter-car's as one block. Feed them to a ``ride.RunTally`` and
    an ``output.ColumnWriter`` to rate and write a long route as it runs. The inputs are checked before the
    first block is asked for."""
    run = resolve_run(
        scenario,
        model,
        ground_contact,
        setup,
        backend,
        rut=rut,
        field=field,
        lateral_offset_m=lateral_offset_m,
        frame_interval_s=frame_interval_s,
    )
    return run.blocks(progress)


MAX_PASSES = 100
"""Most passes of one ``run --passes`` (a convoy of a hundred vehicles; every pass is held in memory)."""
MAX_CONVOY_OFFSET_M = 5.0
"""Largest lateral offset between the vehicles of a convoy, m: wider than a lane is another lane."""


def check_passes(scenario: Scenario, passes: int, convoy_offset_m: float = 0.0) -> None:
    """Refuse a number of passes that is not a count >= 1, a convoy offset without a vehicle to offset, or
    passes over snow that keeps no rut."""
    if isinstance(passes, bool) or not isinstance(passes, int) or not 1 <= passes <= MAX_PASSES:
        raise ParameterError("passes", passes, f"an integer in [1, {MAX_PASSES}] (every pass is held in memory)")
    check_finite("convoy_offset_m", convoy_offset_m)
    if abs(convoy_offset_m) > MAX_CONVOY_OFFSET_M:
        raise ParameterError(
            "convoy_offset_m", convoy_offset_m, f"[-{MAX_CONVOY_OFFSET_M:g}, {MAX_CONVOY_OFFSET_M:g}] m (one lane)"
        )
    if passes < 2 and convoy_offset_m != 0.0:
        raise ParameterError("convoy_offset_m", convoy_offset_m, "0 unless passes >= 2")
    if scenario.snow.memory != "plastic":
        raise ParameterError("snow_memory", scenario.snow.memory, "plastic for passes over the same snow")


def simulate_passes(
    scenario: Scenario,
    model: ModelName | str = "quarter",
    passes: int = 2,
    convoy_offset_m: float = 0.0,
    ground_contact: GroundContact | str = "wong",
    backend: Backend | str = "compiled",
    setup: VehicleSetup | None = None,
    frame_interval_s: float | None = None,
    field: SnowField | None = None,
    progress=None,
) -> list[Result]:
    """``passes`` runs over the same snow, each vehicle ``convoy_offset_m`` to the left of the one before: a convoy,
    or one vehicle driving the same stretch again (offset 0). Results per pass; ``progress(passes_done,
    passes)`` before each pass and after the last.

    The snow's memory is a ``SnowField`` over the lane (nodes 2 mm along the track, strips 2 cm across): each
    wheel track meets the strips under its tyre width (``SnowField``) and presses them, step by step. An
    offset of a tyre width or more meets virgin snow. With ``frame_interval_s`` (MuJoCo models) each pass keeps
    the field's surface that often (``Result.snow_field``), the ruts of the passes before included. ``field``
    (default ``lane_field``) is the snow the passes meet and leave their ruts in.
    """
    check_passes(scenario, passes, convoy_offset_m)
    entry = model_named(model)
    field = lane_field(scenario, entry.name, passes, convoy_offset_m) if field is None else field
    width_m = scenario.corner.tire_width_m
    results = []
    for index in range(passes):
        if progress is not None:
            progress(index, passes)
        y_m = index * convoy_offset_m
        if entry.multibody:  # presses the field step by step
            frames = {"field": field, "lateral_offset_m": y_m, "frame_interval_s": frame_interval_s}
            results.append(simulate(scenario, entry.name, ground_contact, None, backend, setup=setup, **frames))
        else:  # one rut along its run: the field takes it after the pass
            rut = field.track(y_m, width_m)
            results.append(simulate(scenario, entry.name, ground_contact, rut, backend, setup=setup))
            field.press(y_m, width_m, rut)
    if progress is not None:
        progress(passes, passes)
    return results


def lane_field(scenario: Scenario, model: str, passes: int = 1, convoy_offset_m: float = 0.0) -> SnowField:
    """A ``SnowField`` for the model's runs over the scenario: the track, from a wheelbase and two metres behind
    x = 0 to as far beyond its end; across it the vehicle's tracks, ``passes`` times ``convoy_offset_m`` apart,
    and a tyre width either side.

    Raises:
        ParameterError: a field beyond the memory budget, naming ``passes`` when they widen it.
    """
    check_finite("convoy_offset_m", convoy_offset_m)
    reach_m = HMMWV_WHEELBASE_M + 2.0  # the runs' tracks begin a wheelbase and a metre behind x = 0
    lateral_m = abs(convoy_offset_m) * (passes - 1)
    half_width_m = model_named(model).lane_half_width_m + lateral_m + scenario.corner.tire_width_m
    try:
        return SnowField(scenario, -reach_m, scenario.distance_m + reach_m, half_width_m)
    except ParameterError as error:  # the field's extent is the route's and the convoy's
        if error.name != "end_m" or passes == 1:
            raise
        raise ParameterError("passes", passes, f"a route and convoy whose snow field fits: {error.valid}") from None


RECORDED_FIELD_MAX_M = 50.0
"""Longest track whose snow field a recording shows as a height map, m: the field holds 2 mm by 2 cm nodes and
its frames every 2 cm, which a longer route would not fit in memory (a recording then shows the wheels' ruts)."""
RECORDED_FRAME_VALUES = 2e7
"""Most values the recorded frames of a run's snow field may hold (160 MB): a longer run's frames are sparser."""


def recorded_frame_interval_s(scenario: Scenario, field: SnowField, runs: int = 1) -> float:
    """Time between recorded frames of the field: ``results.FRAME_INTERVAL_S``, or sparser for a long run (or
    ``runs`` of them in one recording), s."""
    from snowcontact.multibody.results import FRAME_INTERVAL_S, FRAME_NODE_STRIDE

    strips, nodes = field.sinkage_m.shape
    frames = max(RECORDED_FRAME_VALUES // (runs * strips * math.ceil(nodes / FRAME_NODE_STRIDE)), 2)
    run_s = (field.x_m[-1] - field.x_m[0]) / scenario.speed_mps  # a run covers at most its field
    return max(FRAME_INTERVAL_S, run_s / frames)


def recorded_run(run: ResolvedRun) -> tuple[ResolvedRun, str | None]:
    """The run as a recording shows it, and a warning line or None: a MuJoCo model on plastic snow under the snow
    law runs on a lane snow field whose surface it keeps every so often (``recorded_frame_interval_s``), on
    tracks up to ``RECORDED_FIELD_MAX_M``; a longer track keeps the wheels' ruts, which the warning says."""
    scenario = run.scenario
    if not run.model.multibody or run.ground_contact != "wong" or scenario.snow.memory != "plastic":
        return run, None
    if scenario.distance_m > RECORDED_FIELD_MAX_M:
        return run, (
            f"the recording shows the wheels' ruts, not the snow field: the track ({scenario.distance_m:g} m) is "
            f"longer than {RECORDED_FIELD_MAX_M:g} m"
        )
    field = lane_field(scenario, run.model.name)
    return with_field(run, field, recorded_frame_interval_s(scenario, field)), None


def with_field(run: ResolvedRun, field: SnowField, frame_interval_s: float | None = None) -> ResolvedRun:
    """The same run on a snow field, checked as ``resolve_run`` checks one (the scenario is this run's own)."""
    return resolve_run(
        run.scenario,
        run.model.name,
        run.ground_contact,
        run.setup,
        run.backend,
        field=field,
        frame_interval_s=frame_interval_s,
        lateral_offset_m=run.lateral_offset_m,
        window_ahead_m=run.window_ahead_m,
    )


def check_recorded_passes(run: ResolvedRun, option: str, value) -> None:
    """Refuse to record passes a recording cannot show: the analytic model's (no snow field), or over more than
    ``RECORDED_FIELD_MAX_M``; ``option`` and ``value`` are the recording's option, which the error names."""
    if not run.model.multibody:
        raise ParameterError("model", run.model.name, "a MuJoCo model to record passes (their snow field)")
    if run.scenario.distance_m > RECORDED_FIELD_MAX_M:
        raise ParameterError(option, value, f"unset for passes over more than {RECORDED_FIELD_MAX_M:g} m")
