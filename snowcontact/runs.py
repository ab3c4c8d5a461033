"""One way through the code: ``simulate`` for every model, and ``RunSpec``, the one option table.

``simulate(scenario, model=...)`` runs the analytic quarter-car or a MuJoCo model
and returns a ``Result`` of the same shape whichever made it. ``RunSpec`` is a
run as a user states it (names, units, defaults, help texts in its fields'
metadata): the command line builds ``run``, ``sweep`` and ``speed-limit`` from
it, so the three share names, defaults, help and validation, and a sweep row is
the ``run`` of the same spec.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Literal

from snowcontact.errors import ParameterError, check_choice, check_finite
from snowcontact.multibody.simulation import (
    BACKENDS,
    GROUND_CONTACTS,
    MUJOCO_MODELS,
    GroundContact,
    check_ground_contact,
    mujoco_blocks,
)
from snowcontact.params import HMMWV_WHEEL_TORQUE_LIMIT_NM, HMMWV_WHEELBASE_M
from snowcontact.quarter_car import simulate_quarter_car
from snowcontact.result import Result
from snowcontact.ride import ABSORBED_POWER_LIMIT_W, SHOCK_LIMIT_G, CrossingMetrics, RunTally
from snowcontact.scenario import (
    DEFAULT_DT_S,
    OBSTACLE_SIDES,
    SNOW_SURFACES,
    TIRE_CONTACTS,
    TRACK_Y_M,
    ObstacleSide,
    Scenario,
    SnowSurface,
    TireContact,
    chirp_scenario,
    obstacle_scenario,
    road_scenario,
    survey_scenario,
    wheel_track_sides,
)
from snowcontact.snow import (
    FINAL_DENSITY_READINGS,
    SNOW_MEMORIES,
    FinalDensityReading,
    RutMemory,
    SnowCover,
    SnowField,
    SnowMemory,
)
from snowcontact.terrain import (
    ISO_8608_CLASSES,
    OBSTACLES,
    PROFILE_MODES,
    SURVEY_LINE_GAP_M,
    CircularBump,
    ProfileMode,
    read_terrain_file,
)
from snowcontact.tire import CONTACT_FORCES, DRIVES, TIRE_MODELS, ContactForce, Drive, TireModel, VehicleSetup
from snowcontact.vehicles import VEHICLES, vehicle

ModelKind = Literal["quarter", "quarter-mujoco", "half-mujoco", "full-mujoco"]
MODELS: tuple[str, ...] = ("quarter", *MUJOCO_MODELS)
REPORT_TEST_DENSITY_GCC = 0.25
"""The test day's density is not in the report; its simulation density is used (model-notes 5)."""


def simulate(
    scenario: Scenario,
    model: ModelKind = "quarter",
    ground_contact: GroundContact = "wong",
    rut: RutMemory | None = None,
    backend: str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    *,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
) -> Result:
    """Run a scenario on a model: ``quarter`` (analytic), ``quarter-mujoco``, ``half-mujoco`` or ``full-mujoco``.

    Args:
        ground_contact: MuJoCo models: ``wong`` (the snow law) or ``native``
            (MuJoCo's own contact, bare ground); the analytic model is ``wong``.
        rut: plastic rut memory to read and press (multi-pass runs); None makes a
            fresh one for plastic snow.
        field: MuJoCo models, plastic snow: a ``SnowField`` the run meets and presses under its wheel
            tracks (instead of ``rut``), ``lateral_offset_m`` to the left of the vehicle's centre line.
        frame_interval_s: with a field, keep its surface every so often (``Result.snow_field``), s.
        backend: MuJoCo models: ``compiled`` (native callback) or ``python`` (the reference).
        progress: ``progress(steps_done, steps)``, called now and then on long step loops, or None.
        setup: MuJoCo models: tyre, force direction and drive (default ``default_setup``);
            the analytic model is the report's (``VehicleSetup.as_in_report()``).
    """
    if scenario.outputs != "held":  # the run is held whole here, whatever it was budgeted for
        scenario = dataclasses.replace(scenario, outputs="held")
    blocks = simulate_blocks(
        scenario,
        model,
        ground_contact,
        rut,
        backend,
        progress,
        setup,
        field=field,
        lateral_offset_m=lateral_offset_m,
        frame_interval_s=frame_interval_s,
    )
    return Result.concatenate(list(blocks))


def simulate_blocks(
    scenario: Scenario,
    model: ModelKind = "quarter",
    ground_contact: GroundContact = "wong",
    rut: RutMemory | None = None,
    backend: str = "compiled",
    progress=None,
    setup: VehicleSetup | None = None,
    *,
    field: SnowField | None = None,
    lateral_offset_m: float = 0.0,
    frame_interval_s: float | None = None,
) -> Iterator[Result]:
    """``simulate``'s run as consecutive blocks of rows, each a ``Result``: the MuJoCo models' in memory that
    does not grow with the run (``mujoco_blocks``), the analytic quarter-car's as one block. Feed them to a
    ``ride.RunTally`` and an ``output.ColumnWriter`` to rate and write a long route as it runs."""
    setup = default_setup(model, ground_contact) if setup is None else setup
    check_model_options(scenario, model, ground_contact, setup)
    check_choice("backend", backend, BACKENDS)
    if model == "quarter":
        if scenario.outputs != "held":  # the analytic quarter-car holds its run whole
            scenario = dataclasses.replace(scenario, outputs="held")
        if field is not None:
            raise ParameterError("field", "a snow field", "None for model quarter (one rut, RutMemory)")
        yield simulate_quarter_car(scenario, rut, progress)
        return
    yield from mujoco_blocks(
        scenario,
        model,
        ground_contact,
        rut,
        backend,
        progress,
        setup,
        field=field,
        lateral_offset_m=lateral_offset_m,
        frame_interval_s=frame_interval_s,
    )


def simulate_passes(
    scenario: Scenario,
    model: ModelKind = "quarter",
    passes: int = 2,
    convoy_offset_m: float = 0.0,
    ground_contact: GroundContact = "wong",
    backend: str = "compiled",
    setup: VehicleSetup | None = None,
    frame_interval_s: float | None = None,
    field: SnowField | None = None,
) -> list[Result]:
    """``passes`` runs over the same snow, each vehicle ``convoy_offset_m`` to the left of the one before: a convoy,
    or one vehicle driving the same stretch again (offset 0). Results per pass.

    The snow's memory is a ``SnowField`` over the lane (nodes 2 mm along the track, strips 2 cm across): each
    wheel track meets the mean rut under its tyre width and presses the strips it covers, step by step. An
    offset of a tyre width or more meets virgin snow. With ``frame_interval_s`` (MuJoCo models) each pass keeps
    the field's surface that often (``Result.snow_field``), the ruts of the passes before included. ``field``
    (default ``lane_field``) is the snow the passes meet and leave their ruts in.
    """
    if isinstance(passes, bool) or not isinstance(passes, int) or passes < 1:
        raise ParameterError("passes", passes, "an integer >= 1")
    if scenario.snow.memory != "plastic":
        raise ParameterError("snow_memory", scenario.snow.memory, "plastic for passes over the same snow")
    field = lane_field(scenario, model, passes, convoy_offset_m) if field is None else field
    results = []
    for index in range(passes):
        y_m = index * convoy_offset_m
        if model == "quarter":  # one rut along its run: the field takes it after the pass
            rut = field.track(y_m, scenario.corner.tire_width_m)
            results.append(simulate(scenario, model, ground_contact, rut, backend, setup=setup))
            field.press(y_m, scenario.corner.tire_width_m, rut)
        else:
            frames = {"field": field, "lateral_offset_m": y_m, "frame_interval_s": frame_interval_s}
            results.append(simulate(scenario, model, ground_contact, None, backend, setup=setup, **frames))
    return results


def lane_field(scenario: Scenario, model: str, passes: int = 1, convoy_offset_m: float = 0.0) -> SnowField:
    """A ``SnowField`` for the model's runs over the scenario: the track, from a wheelbase and two metres behind
    x = 0 to as far beyond its end; across it the vehicle's tracks, ``passes`` times ``convoy_offset_m`` apart,
    and a tyre width either side."""
    check_finite("convoy_offset_m", convoy_offset_m)
    half_track_m = TRACK_Y_M if model == "full-mujoco" else 0.0
    reach_m = HMMWV_WHEELBASE_M + 2.0  # the runs' tracks begin a wheelbase and a metre behind x = 0
    lateral_m = abs(convoy_offset_m) * (passes - 1)
    half_width_m = half_track_m + lateral_m + scenario.corner.tire_width_m
    return SnowField(scenario, -reach_m, scenario.distance_m + reach_m, half_width_m)


def default_setup(model: str, ground_contact: str = "wong") -> VehicleSetup:
    """The MuJoCo models' default: radial tyre, normal force, torque drive; the report's for the analytic
    quarter-car and for native contact (MuJoCo's round collider at constant speed)."""
    if model == "quarter" or ground_contact == "native":
        return VehicleSetup.as_in_report()
    return VehicleSetup()


def check_model_options(scenario: Scenario, model: str, ground_contact: str, setup: VehicleSetup | None = None) -> None:
    """Refuse a model option this scenario cannot have, before any work (sweeps check every case with it)."""
    check_choice("model", model, MODELS)
    check_choice("ground_contact", ground_contact, GROUND_CONTACTS)
    setup = default_setup(model, ground_contact) if setup is None else setup
    if model == "quarter" and ground_contact != "wong":
        raise ParameterError("ground_contact", ground_contact, "wong for model quarter")
    if model == "quarter" and not setup.is_report:
        for name, value, report in zip(
            ("tire_model", "contact_force", "drive"),
            (setup.tire_model, setup.contact_force, setup.drive),
            ("point", "vertical", "constant-speed"),
            strict=True,
        ):
            if value != report:
                raise ParameterError(name, value, f"{report} for model quarter (the report's analytic model)")
    if model != "full-mujoco" and scenario.obstacle_side != "both":
        raise ParameterError("obstacle_side", scenario.obstacle_side, "both for models other than full-mujoco")
    if model != "quarter":
        check_ground_contact(scenario, ground_contact, setup)


def parse_obstacle(name: str) -> CircularBump | str:
    """``flat``, a table-1 bump name, or ``height_m:chord_m`` (e.g. ``0.05:0.3``)."""
    if name in OBSTACLES or name == "flat":
        return name
    forms = "flat, " + ", ".join(OBSTACLES) + " or height_m:chord_m (e.g. 0.05:0.3)"
    try:
        height_m, chord_m = (float(part) for part in name.split(":"))
    except ValueError:
        raise ParameterError("obstacle", name, forms) from None
    try:
        return CircularBump(height_m, chord_m)
    except ParameterError as error:
        raise ParameterError("obstacle", name, f"{forms}, with {error.name} {error.valid}") from None


def option(default, help: str, metavar: str | None = None, choices=None, sweep: bool = False):
    """A ``RunSpec`` field with its command-line help; ``sweep``: a list of values in ``sweep``."""
    return field(default=default, metadata={"help": help, "metavar": metavar, "choices": choices, "sweep": sweep})


@dataclass(frozen=True)
class RunSpec:
    """One run as a user states it; each field is one option of ``run``, ``sweep`` and ``speed-limit``.

    Fields marked ``sweep`` take lists in ``sweep`` and ``speed-limit``. ``scenario()``
    validates and builds the run; ``simulate()`` runs it.
    """

    model: ModelKind = option("quarter", "vehicle model", choices=MODELS, sweep=True)
    vehicle: str = option("hmmwv", "vehicle preset", choices=tuple(VEHICLES), sweep=True)
    ground_pressure_kpa: float | None = option(
        None, "static ground pressure, kPa (default: the preset's, 55 for hmmwv, 13.8 for lgp)", "P"
    )
    obstacle: str | None = option(
        None, "obstacle: flat, bump1-3 (report table 1) or height_m:chord_m (default bump1)", "NAME", sweep=True
    )
    speed_kmh: float | None = option(
        None,
        "forward speed, km/h (default: the report's test speed of the bump, 8 for bumps 1-2, 16 for bump 3; "
        "8 for flat, chirp and roads)",
        "V",
        sweep=True,
    )
    obstacle_side: ObstacleSide = option(
        "both",
        "full car: the wheel tracks the bump lies under: both (across the lane), left or right (the other track flat)",
        choices=OBSTACLE_SIDES,
        sweep=True,
    )
    run_up_m: float = option(5.0, "flat distance from the start to the bump's leading edge or the road, m", "L")
    run_out_m: float = option(5.0, "distance after the bump's trailing edge, m", "L")
    snow_depth_m: float = option(0.0, "snow depth, m; 0 = bare ground", "H", sweep=True)
    snow_density_gcc: float = option(
        REPORT_TEST_DENSITY_GCC, "initial snow density, g/cm^3 (the report's simulation density)", "RHO", sweep=True
    )
    final_density: FinalDensityReading = option(
        "crrel",
        "density the snow compacts to: crrel (CRREL 95-7: 0.50-0.65 g/cm^3 by contact pressure), or the report's "
        "eq. 6 read literally, rho_f (1 + b_s/b) = 1.19 g/cm^3 (above ice, the report's), or alternative "
        "rho_f (1 + b/b_s)",
        choices=FINAL_DENSITY_READINGS,
    )
    snow_memory: SnowMemory = option(
        "plastic", "plastic: compacted snow keeps its rut; elastic: the report's memoryless law", choices=SNOW_MEMORIES
    )
    profile: ProfileMode | None = option(
        None,
        "wheel-following profile of point tyres (the radial tyre's rays meet the ground itself): envelope "
        "(exact locus of the rolling tyre; in study S9 closest to native MuJoCo "
        "contact on bumps 1-2, report closer on bump 3), point (the ground itself, a point-following tyre), report "
        "(the report's modified chord, eqs. 11-14) (default envelope; point for the chirp, a ground input in time)",
        choices=PROFILE_MODES,
    )
    tire_contact: TireContact = option(
        "unilateral", "unilateral: the tyre cannot pull; bilateral: the report's linear spring", choices=TIRE_CONTACTS
    )
    ground_contact: GroundContact = option(
        "wong",
        "MuJoCo models: wong (snow-law callback) or native (MuJoCo contact, bare ground only)",
        choices=GROUND_CONTACTS,
    )
    tire_model: TireModel | None = option(
        None,
        "MuJoCo models: radial (radial springs round the lower arc, each pressing its own snow column: it "
        "envelopes obstacles) or point (the report's one-point tyre) (default radial; point for the analytic "
        "quarter-car and native contact)",
        choices=TIRE_MODELS,
        sweep=True,
    )
    contact_force: ContactForce | None = option(
        None,
        "point tyre: normal (the ground reaction along the normal of the surface it stands on) or vertical (the "
        "report's) (default normal; vertical for the analytic quarter-car)",
        choices=CONTACT_FORCES,
    )
    drive: Drive | None = option(
        None,
        "MuJoCo models: torque (a PI speed controller drives the wheels, capped by the driveline and by traction; "
        "the vehicle slows on obstacles and snow and may get stuck) or constant-speed (the report's) (default "
        "torque; constant-speed for the analytic quarter-car and native contact)",
        choices=DRIVES,
        sweep=True,
    )
    wheel_torque_limit_nm: float = option(
        HMMWV_WHEEL_TORQUE_LIMIT_NM,
        "largest drive torque per wheel with --drive torque, N m (default: the HMMWV's first gear, high range)",
        "T",
        sweep=True,
    )
    cab_mounts: str = option(
        "on",
        "full car: the cab rides on its four rubber body mounts (on) or is rigid on the frame (off)",
        choices=("on", "off"),
        sweep=True,
    )
    snow_surface: SnowSurface = option(
        "uniform",
        "virgin snow surface over an obstacle: uniform (the same depth before, on and after it: the report's test "
        "protocol) or level (flat at the depth away from it, thinner on top of it)",
        choices=SNOW_SURFACES,
    )
    terrain_file: str | None = option(
        None,
        "replace obstacle and snow depth by a measured terrain: a CSV with columns x_m, ground_m, snow_depth_m "
        "[, snow_density_gcc] [, y_m]; with y_m (m, left +y) the rows of each y are one survey line, lines at most "
        f"{SURVEY_LINE_GAP_M:g} m apart, linear between them: the full car's tracks run on their own lines, the "
        "others along y = 0",
        "FILE.csv",
    )
    dt_s: float = option(DEFAULT_DT_S, "integration step, s", "DT")
    chirp: bool = option(False, "replace the obstacle by the report's chirp ground input in time")
    chirp_f0_hz: float = option(0.0, "chirp start frequency, Hz", "F")
    chirp_f1_hz: float = option(15.0, "chirp end frequency, Hz", "F")
    chirp_duration_s: float = option(60.0, "chirp duration, s", "T")
    chirp_amplitude_m: float = option(0.0254, "chirp amplitude, m", "A")
    iso_road: str | None = option(
        None, "replace the obstacle by a random ISO 8608 road of class A-H (seeded)", "CLASS", tuple(ISO_8608_CLASSES)
    )
    road_length_m: float = option(100.0, "ISO road length, m", "L")
    road_seed: int = option(0, "ISO road random seed", "N")

    def __post_init__(self) -> None:
        for spec_field in dataclasses.fields(self):
            choices, value = spec_field.metadata["choices"], getattr(self, spec_field.name)
            if choices is not None and value is not None:
                check_choice(spec_field.name, value, choices)
        if self.chirp and self.obstacle is not None:
            raise ParameterError("obstacle", self.obstacle, "no obstacle with --chirp (the chirp is the ground input)")
        if self.iso_road is not None and (self.chirp or self.obstacle is not None):
            raise ParameterError("iso_road", self.iso_road, "alone: not with --chirp or --obstacle")
        if self.terrain_file is not None and (self.chirp or self.obstacle is not None or self.iso_road is not None):
            raise ParameterError("terrain_file", self.terrain_file, "alone: not with --chirp, --obstacle or --iso-road")
        if self.obstacle_side != "both" and (self.chirp or self.iso_road is not None or self.terrain_file is not None):
            raise ParameterError("obstacle_side", self.obstacle_side, "both for the chirp, roads and terrain files")
        if self.terrain_file is not None and self.snow_depth_m != 0.0:
            raise ParameterError("snow_depth_m", self.snow_depth_m, "unset with --terrain-file (it gives the depths)")

    @property
    def ground_label(self) -> str:
        """The ground in words, for summaries."""
        if self.terrain_file is not None:
            return f"terrain {self.terrain_file}"
        if self.iso_road is not None:
            return f"ISO 8608 class {self.iso_road} road ({self.road_length_m:g} m, seed {self.road_seed})"
        return "chirp ground input" if self.chirp else self.obstacle or "bump1"

    @property
    def label(self) -> str:
        """The case in a few words: model, vehicle, ground, speed, snow."""
        speed = "test speed" if self.speed_kmh is None else f"{self.speed_kmh:g} km/h"
        return (
            f"{self.model} {self.vehicle} over {self.ground_label} at {speed}, "
            f"{self.snow_depth_m:g} m of {self.snow_density_gcc:g} g/cm^3 snow"
        )

    @property
    def setup(self) -> VehicleSetup:
        """Tyre, force direction and drive: the model's defaults where the spec leaves them."""
        default = default_setup(self.model, self.ground_contact)
        if (self.tire_model or default.tire_model) == "radial" and self.contact_force not in (None, "normal"):
            raise ParameterError(
                "contact_force",
                self.contact_force,
                "normal or unset with the radial tyre (its rays set the directions)",
            )
        return VehicleSetup(
            self.tire_model or default.tire_model,
            self.contact_force or default.contact_force,
            self.drive or default.drive,
            self.wheel_torque_limit_nm,
            cab_mounts=self.cab_mounts == "on",
        )

    def scenario(self, outputs: str = "held") -> Scenario:
        """The validated scenario of this run; ``outputs`` how its rows will be kept (``Scenario.outputs``). The
        analytic quarter-car holds its run whole and native contact samples its whole track: both are budgeted
        as held."""
        corner = vehicle(self.vehicle, self.ground_pressure_kpa)
        snow = SnowCover(self.snow_depth_m, self.snow_density_gcc, self.final_density, self.snow_memory)
        outputs = "held" if self.model == "quarter" or self.ground_contact == "native" else outputs
        options = dict(snow=snow, tire_contact=self.tire_contact, dt_s=self.dt_s, outputs=outputs)
        if self.profile is not None:
            options["profile"] = self.profile
        elif self.ground_contact == "native" or self.setup.tire_model == "radial":
            options["profile"] = "point"  # the mesh or the rays shape the contact: the ground itself
        options["snow_surface"] = self.snow_surface
        if self.terrain_file is not None:
            return survey_scenario(corner, read_terrain_file(self.terrain_file), self.speed_kmh, **options)
        if self.iso_road is not None:
            return road_scenario(
                corner, self.iso_road, self.road_length_m, self.road_seed, self.speed_kmh, self.run_up_m, **options
            )
        if self.chirp:
            return chirp_scenario(
                corner,
                self.chirp_amplitude_m,
                self.chirp_f0_hz,
                self.chirp_f1_hz,
                self.chirp_duration_s,
                self.speed_kmh,
                **options,
            )
        obstacle = parse_obstacle(self.obstacle or "bump1")
        options["obstacle_side"] = self.obstacle_side
        return obstacle_scenario(corner, obstacle, self.speed_kmh, self.run_up_m, self.run_out_m, **options)

    def simulate(self, rut: RutMemory | None = None, progress=None) -> Result:
        return simulate(self.scenario(), self.model, self.ground_contact, rut, progress=progress, setup=self.setup)

    def simulate_blocks(
        self,
        rut: RutMemory | None = None,
        progress=None,
        field: SnowField | None = None,
        frame_interval_s=None,
        outputs: str = "held",
    ) -> Iterator[Result]:
        """``simulate_blocks`` of this spec's scenario and model; ``outputs="streamed"`` budgets memory for a
        consumer that keeps no block (``Scenario.outputs``)."""
        return simulate_blocks(
            self.scenario(outputs),
            self.model,
            self.ground_contact,
            rut,
            progress=progress,
            setup=self.setup,
            field=field,
            frame_interval_s=frame_interval_s,
        )

    def tally(self, rut: RutMemory | None = None, progress=None) -> RunTally:
        """The run's ``RunTally``, gathered block by block (the run is never held whole)."""
        tally = RunTally()
        for block in self.simulate_blocks(rut, progress, outputs="streamed"):
            tally.add(block)
        return tally


SWEEP_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunSpec) if f.metadata["sweep"])
"""The fields that take lists in ``sweep`` and ``speed-limit``, in grid order."""


def run_summary(spec: RunSpec, run: RunTally, ride: CrossingMetrics, warnings: Sequence[str] = ()) -> str:
    """What ran, each wheel's forces and rut, the ride measures that mean something for it, and its warnings.

    An obstacle crossing is rated by the NRMM shock; a road's steady part by absorbed
    power and ISO 2631-1 r.m.s. too. ``run`` is the run's ``RunTally``.
    """
    scenario = run.scenario
    snow = scenario.snow
    cover = "bare ground"
    surveyed = scenario.surveyed_cover(wheel_track_sides(run.model))
    if surveyed is not None:
        depth, density = surveyed
        cover = (
            f"surveyed snow up to {depth.max():g} m at {density.min():g}-{density.max():g} g/cm^3 "
            f"({snow.memory}, {snow.final_density} reading)"
        )
    elif not snow.is_bare:
        surface = ", level surface" if scenario.snow_surface == "level" else ""
        cover = (
            f"{snow.depth_m:g} m of {snow.density_gcc:g} g/cm^3 snow ({snow.memory}, {snow.final_density} reading"
            f"{surface})"
        )
    contact = f", {spec.ground_contact} contact" if run.model in MUJOCO_MODELS else ""
    parts = []
    for wheel, lowest in run.wheel_force_min_n.items():
        label = f"{wheel} " if len(run.wheel_force_min_n) > 1 else ""
        lift_off = ", the tyre pulled on the ground" if lowest < 0.0 else ""
        lift_off = lift_off or (", the wheel left the ground" if lowest == 0.0 else "")
        parts.append(
            f"{label}normal force variation {run.wheel_force_max_n[wheel] - lowest:.1f} N "
            f"(min {lowest:.1f} N{lift_off}), {label}max rut depth {run.wheel_sinkage_max_m[wheel] * 100:.2f} cm"
        )
    vibration = ""
    if ride.absorbed_power_w is not None:
        vibration = (
            f", over the road: absorbed power {ride.absorbed_power_w:.2f} W (limit {ABSORBED_POWER_LIMIT_W:g} W), "
            f"ISO 2631-1 Wk r.m.s. {ride.weighted_rms_accel_mps2:.3f} m/s^2"
        )
    motion = ""
    if ride.mean_motion_resistance_n is not None:
        setup = spec.setup
        outcome = "crossed" if ride.crossed else f"STUCK: the vehicle stopped at x = {ride.stopped_at_m:.2f} m"
        motion = (
            f"; {setup.tire_model} tyre, "
            + ("forces along its rays" if setup.tire_model == "radial" else f"{setup.contact_force} force")
            + f", {setup.drive} drive: {outcome}, speed down to "
            f"{ride.min_speed_mps * 3.6:.2f} km/h (loss {ride.speed_loss_mps * 3.6:.2f} km/h), mean motion resistance "
            f"{ride.mean_motion_resistance_n:.0f} N"
        )
    belly = (
        f"HIGH-CENTRED: the belly reaches the snow or obstacle (clearance down to {ride.min_belly_clearance_m:.3f} m)"
        if ride.high_centred
        else f"belly clearance at least {ride.min_belly_clearance_m:.3f} m"
    )
    text = (
        f"{run.model} {spec.vehicle} ({scenario.corner.static_ground_pressure_pa / 1e3:.4g} kPa) over "
        f"{spec.ground_label} at {scenario.speed_kmh:g} km/h on {cover}, {scenario.profile} profile, "
        f"{scenario.tire_contact} tyre{contact}: " + "; ".join(parts) + f"{motion}; {belly}; at the seat: "
        f"peak acceleration {ride.peak_seat_accel_mps2:.3f} m/s^2 (unfiltered), "
        f"NRMM shock (30 Hz low-pass) {ride.peak_shock_g:.3f} g (limit {SHOCK_LIMIT_G:g} g){vibration}."
    )
    return "\n".join([text, *(f"warning: {w}" for w in warnings)])
