"""``RunSpec``: a run as a user states it, the one option table of ``run``, ``sweep`` and ``speed-limit``.

Each field is one option (names, units, defaults and help texts in its metadata): the command line builds
the three commands and their TOML config files from it, so they share names, defaults, help and validation,
and a sweep row is the ``run`` of the same spec. ``RunSpec.resolve`` turns it into the run
(``runs.resolve_run``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from snowcontact.errors import ParameterError, check_choice
from snowcontact.models import GROUND_CONTACTS, MODELS, GroundContact, ModelName
from snowcontact.params import HMMWV_WHEEL_TORQUE_LIMIT_NM
from snowcontact.result import Result
from snowcontact.ride import RunTally
from snowcontact.runs import ResolvedRun, resolve_run
from snowcontact.scenario import (
    DEFAULT_DT_S,
    OBSTACLE_SIDES,
    SNOW_SURFACES,
    TIRE_CONTACTS,
    ObstacleSide,
    Scenario,
    SnowSurface,
    TireContact,
    chirp_scenario,
    obstacle_scenario,
    road_scenario,
    survey_scenario,
)
from snowcontact.snow import (
    FINAL_DENSITY_READINGS,
    SNOW_MEMORIES,
    FinalDensityReading,
    RutMemory,
    SnowCover,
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
from snowcontact.tire import (
    CONTACT_FORCES,
    DRIVES,
    RAY_LAWS,
    TIRE_MODELS,
    ContactForce,
    Drive,
    RayLaw,
    TireModel,
    VehicleSetup,
)
from snowcontact.vehicles import VEHICLES, vehicle

REPORT_TEST_DENSITY_GCC = 0.25
"""The test day's density is not in the report; its simulation density is used (0.25 g/cc, report section 5)."""

GROUND_INPUT_OPTIONS = {
    "chirp": ("chirp_f0_hz", "chirp_f1_hz", "chirp_duration_s", "chirp_amplitude_m"),
    "iso_road": ("road_length_m", "road_seed"),
}
"""The options that shape one ground input, by the option that chooses it."""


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

    Fields marked ``sweep`` take lists in ``sweep`` and ``speed-limit``. ``scenario()`` builds the scenario
    it states, ``resolve()`` the checked run (``runs.resolve_run``); ``simulate()`` and ``tally()`` run it.
    """

    model: ModelName = option(
        "quarter",
        "vehicle model: " + "; ".join(f"{name}, {m.description}" for name, m in MODELS.items()),
        choices=tuple(MODELS),
        sweep=True,
    )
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
        "density the snow compacts to: crrel (CRREL 95-7's table: 0.50-0.65 g/cm^3 by contact pressure), crrel-eq7 "
        "(its eq. 7 fit, 0.519 + 0.0023 g/cm^3 per kPa, at most ice: 0.65 g/cm^3 for the HMMWV), or the report's "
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
    ray_law: RayLaw = option(
        "square-root",
        "radial tyre: the rays' law: square-root (its load grows in proportion to its deflection, as a pneumatic "
        "tyre's, at k_u over its loads; a semi-elliptic footprint) or linear (load ~ deflection^1.5: 0.79 k_u at "
        "half the static load, 1.26 k_u at twice)",
        choices=RAY_LAWS,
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
        "protocol), deposited (snow that fell without wind: the ground's relief smoothed at wavelengths up to about "
        "the depth, Filhol and Sturm 2019) or level (flat at the depth away from it, thinner on top of it)",
        choices=SNOW_SURFACES,
    )
    terrain_file: str | None = option(
        None,
        "replace the obstacle by a measured terrain: a CSV with columns x_m, ground_m [, snow_depth_m "
        "[, snow_density_gcc]] [, y_m]; with snow_depth_m the survey's snow replaces --snow-depth-m, without it the "
        "cover lies on the surveyed ground as --snow-surface says; with y_m (m, left +y) the rows of each y are one "
        "survey line, lines at most "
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
            if isinstance(spec_field.default, bool) and not isinstance(value, bool):  # "no" would read as true
                raise ParameterError(spec_field.name, value, "True or False")
            if isinstance(value, str) and not value.strip():
                raise ParameterError(spec_field.name, value, "a non-empty value (leave the option out for its default)")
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
        for switch, names in GROUND_INPUT_OPTIONS.items():  # set without their ground input, they would do nothing
            if getattr(self, switch) in (False, None):
                for spec_field in dataclasses.fields(self):
                    if spec_field.name in names and getattr(self, spec_field.name) != spec_field.default:
                        flag = "--" + switch.replace("_", "-")
                        raise ParameterError(spec_field.name, getattr(self, spec_field.name), f"unset unless {flag}")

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
        default = MODELS[self.model].default_setup(self.ground_contact)
        if (self.tire_model or default.tire_model) == "radial" and self.contact_force not in (None, "normal"):
            raise ParameterError(
                "contact_force",
                self.contact_force,
                "normal or unset with the radial tyre (its rays set the directions)",
            )
        if (self.tire_model or default.tire_model) != "radial" and self.ray_law != "square-root":
            raise ParameterError("ray_law", self.ray_law, "square-root (unset) unless the tyre is radial")
        drive = self.drive or default.drive
        if drive != "torque" and self.wheel_torque_limit_nm != HMMWV_WHEEL_TORQUE_LIMIT_NM:
            raise ParameterError(
                "wheel_torque_limit_nm", self.wheel_torque_limit_nm, "unset unless the wheels drive (--drive torque)"
            )
        if self.cab_mounts != "on" and not MODELS[self.model].cab:
            with_cab = ", ".join(name for name, model in MODELS.items() if model.cab)
            raise ParameterError("cab_mounts", self.cab_mounts, f"on (unset) unless --model {with_cab}: it has a cab")
        return VehicleSetup(
            self.tire_model or default.tire_model,
            self.contact_force or default.contact_force,
            drive,
            self.wheel_torque_limit_nm,
            cab_mounts=self.cab_mounts == "on",
            ray_law=self.ray_law,
        )

    def scenario(self, outputs: str = "held") -> Scenario:
        """The scenario this spec states; ``outputs`` how its rows will be kept (``Scenario.outputs``). ``resolve``
        makes it the run's (the profile a radial tyre meets, the budget of a model that holds its runs whole)."""
        corner = vehicle(self.vehicle, self.ground_pressure_kpa)
        snow = SnowCover(self.snow_depth_m, self.snow_density_gcc, self.final_density, self.snow_memory)
        if MODELS[self.model].holds_run_whole(self.ground_contact):
            outputs = "held"
        options = dict(snow=snow, tire_contact=self.tire_contact, dt_s=self.dt_s, outputs=outputs)
        if self.profile is not None:
            options["profile"] = self.profile
        elif self.ground_contact == "native":
            options["profile"] = "point"  # the mesh shapes the contact: the ground itself
        options["snow_surface"] = self.snow_surface
        if self.terrain_file is not None:
            terrain = read_terrain_file(self.terrain_file)
            if terrain.surveys_snow and self.snow_depth_m != 0.0:
                raise ParameterError(
                    "snow_depth_m", self.snow_depth_m, "unset with a --terrain-file that gives the snow depths"
                )
            return survey_scenario(corner, terrain, self.speed_kmh, **options)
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

    def resolve(self, outputs: str = "held", **inputs) -> ResolvedRun:
        """This spec's run, resolved and checked (``runs.resolve_run``); ``outputs="streamed"`` budgets memory for
        a consumer that keeps no block (``Scenario.outputs``), ``inputs`` what the run meets (``rut``, ``field``,
        ``frame_interval_s``, ...)."""
        return resolve_run(self.scenario(outputs), self.model, self.ground_contact, self.setup, **inputs)

    def simulate(self, rut: RutMemory | None = None, progress=None) -> Result:
        return Result.concatenate(list(self.resolve(rut=rut, held=True).blocks(progress)))

    def tally(self, rut: RutMemory | None = None, progress=None) -> RunTally:
        """The run's ``RunTally``, gathered block by block (the run is never held whole)."""
        tally = RunTally()
        for block in self.resolve("streamed", rut=rut).blocks(progress):
            tally.add(block)
        return tally


SWEEP_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunSpec) if f.metadata["sweep"])
"""The fields that take lists in ``sweep`` and ``speed-limit``, in grid order."""
