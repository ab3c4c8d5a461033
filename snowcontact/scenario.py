"""A scenario: vehicle, ground, snow, speed and numerics of one run."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from snowcontact.errors import (
    ParameterError,
    check_choice,
    check_finite,
    check_non_negative,
    check_positive,
    check_type,
)
from snowcontact.params import (
    DEPOSITION_CUTOFF_PER_DEPTH,
    GAUSSIAN_SIGMA_PER_CUTOFF,
    HMMWV_TRACK_WIDTH_M,
    snow_strength_pa,
)
from snowcontact.snow import SnowCover, WongSnowLaw, wong_kappa_per_m, wong_max_sinkage_m
from snowcontact.terrain import (
    OBSTACLES,
    ChirpGround,
    CircularBump,
    DepositedSurface,
    FlatGround,
    Ground,
    ProfileMode,
    SurveyedField,
    SurveyedTerrain,
    check_seed,
    iso_8608_road,
    wheel_following,
)
from snowcontact.vehicles import VehicleCorner

SnowSurface = Literal["uniform", "deposited", "level"]
SNOW_SURFACES: tuple[str, ...] = get_args(SnowSurface)
Outputs = Literal["held", "streamed"]
OUTPUTS_KEPT: tuple[str, ...] = get_args(Outputs)
TireContact = Literal["unilateral", "bilateral"]
TIRE_CONTACTS: tuple[str, ...] = get_args(TireContact)
ObstacleSide = Literal["both", "left", "right"]
OBSTACLE_SIDES: tuple[str, ...] = get_args(ObstacleSide)
DEFAULT_DT_S = 5e-4
STEPS_PER_WHEEL_HOP_PERIOD = 20
"""Fewest explicit steps per period of the stiffest mode accepted (accuracy bound)."""
MAX_TRAVEL_PER_STEP_M = 0.02
"""Longest ground travel per step accepted: the ground is sampled at the step stages."""
MEMORY_BUDGET_BYTES = 4e9
"""Most memory one run may plan to hold (assumption: half of an 8 GB laptop)."""
BYTES_PER_STEP = 512
"""What a run holds per step, upper bound: states, sensors, the result's columns and the CSV's copy (measured
from the half-car's 16 columns and MuJoCo sensor rows, rounded up)."""
BYTES_PER_TRACK_M = 100e3
"""What a run holds per metre of track: the sampled surface and snow constants (5 arrays every 0.5 mm) and rut."""
BYTES_PER_ROUTE_M = 4e3
"""What a streamed run holds per metre of route, upper bound: its ground (an ISO road's two tracks at 1 cm peak at
3.3 kB/m while generated, measured); the track window, rut window and a block of rows do not grow with it."""
DEFAULT_SPEED_KMH = 8.0
"""Speed of flat and chirp runs when none is given (the bump 1-2 test speed)."""
TRACK_Y_M = HMMWV_TRACK_WIDTH_M / 2
"""Lateral position of the full car's left wheel track (the right one's is -this), m: left is +y."""


def check_memory(
    name: str,
    value: float,
    distance_m: float,
    speed_kmh: float,
    dt_s: float,
    other_m: float = 0.0,
    outputs: Outputs = "held",
) -> None:
    """Refuse, before anything is allocated, a run whose outputs and track would exceed ``MEMORY_BUDGET_BYTES``.

    ``name`` and ``value`` are the option that sets the run's length, ``other_m``
    the part of the distance it does not set; the message gives its largest
    accepted value (a length in m, or a time in s for the chirp's duration and dt).
    A run whose outputs are ``streamed`` (written block by block) holds its ground
    alone, ``BYTES_PER_ROUTE_M``; one ``held`` whole holds every step's rows too.
    """
    check_choice("outputs", outputs, OUTPUTS_KEPT)
    if outputs == "streamed":
        longest_m = MEMORY_BUDGET_BYTES / BYTES_PER_ROUTE_M
        if distance_m <= longest_m:
            return
        budget = f"the {MEMORY_BUDGET_BYTES / 1e9:g} GB memory budget of a streamed run"
        if name == "chirp_duration_s":
            raise ParameterError(name, value, f"<= {longest_m / (speed_kmh / 3.6):.4g} s within {budget}")
        raise ParameterError(name, value, f"a route of at most {longest_m - other_m:.4g} m within {budget}")
    steps_per_m = 1.0 / (speed_kmh / 3.6 * dt_s)
    bytes_per_m = BYTES_PER_STEP * steps_per_m + BYTES_PER_TRACK_M
    if distance_m * bytes_per_m <= MEMORY_BUDGET_BYTES:
        return
    longest_m = MEMORY_BUDGET_BYTES / bytes_per_m
    budget = f"the {MEMORY_BUDGET_BYTES / 1e9:g} GB memory budget at {speed_kmh:g} km/h and dt_s = {dt_s:g}"
    track_only = BYTES_PER_TRACK_M * distance_m >= MEMORY_BUDGET_BYTES
    if name != "dt_s" and track_only:
        longest_track_m = MEMORY_BUDGET_BYTES / BYTES_PER_TRACK_M - other_m
        if name == "chirp_duration_s":  # its track is the chirp's duration at the speed
            raise ParameterError(name, value, f"<= {longest_track_m / (speed_kmh / 3.6):.4g} s within {budget}")
        raise ParameterError(name, value, f"a track of at most {longest_track_m:.4g} m within {budget}")
    if name == "dt_s" or longest_m - other_m < 1.0:  # no length would fit: the step is what is too small
        smallest_s = (
            BYTES_PER_STEP * distance_m / (speed_kmh / 3.6) / (MEMORY_BUDGET_BYTES - BYTES_PER_TRACK_M * distance_m)
        )
        raise ParameterError("dt_s", dt_s, f">= {smallest_s:.3g} s for this run within {budget}")
    if name == "chirp_duration_s":
        raise ParameterError(name, value, f"<= {longest_m / (speed_kmh / 3.6):.4g} s within {budget}")
    raise ParameterError(name, value, f"<= {max(longest_m - other_m, 0.0):.4g} m within {budget}")


def max_time_step_s(corner: VehicleCorner) -> float:
    """Largest accepted step: 20 steps per wheel-hop period, sqrt((k_s + k_u)/m_u).

    The tyre spring is the stiffest term: snow only softens it (in series), and
    forces set by MuJoCo callbacks are explicit, so the same bound holds there.
    """
    stiffness = corner.spring_stiffness_n_per_m + corner.tire_stiffness_n_per_m
    frequency_hz = math.sqrt(stiffness / corner.unsprung_mass_kg) / (2 * math.pi)
    return 1.0 / (STEPS_PER_WHEEL_HOP_PERIOD * frequency_hz)


@dataclass(frozen=True)
class Scenario:
    """One run from static equilibrium at x = 0 to x = ``distance_m``, at ``speed_kmh`` (a driven vehicle's
    speed controller holds it where the ground lets it).

    Attributes:
        corner: the vehicle corner.
        ground: the ground profile along x.
        distance_m: length of the run, m.
        speed_kmh: constant forward speed, km/h.
        snow: snow cover (depth 0 is bare ground).
        profile: wheel-following mode: ``envelope`` (default: the exact locus of
            the rolling tyre, closest to MuJoCo's native contact in study S9),
            ``point`` (the ground itself, the report's quarter-car) or ``report``
            (the report's modified chord, eqs. 11-14).
        tire_contact: ``unilateral`` (tyre cannot pull, default) or ``bilateral``
            (the report's linear spring).
        dt_s: integration step, s.
        snow_surface: ``uniform`` (default, the report's test protocol: the same
            depth before, on and after an obstacle), ``deposited`` (the surface of
            snow that fell on the ground without wind: the ground's relief smoothed
            at wavelengths up to about the depth, ``deposited_surface``) or ``level``
            (a flat virgin surface at the cover's depth away from the obstacle,
            thinner over it: drifted or filled around it). Uniform and level are
            deposited's limits for snow much thinner and much deeper than the
            obstacle is wide. A ``SurveyedTerrain`` or ``SurveyedField`` ground
            that surveyed the snow brings its own depths and takes ``uniform``
            only; one of the ground alone takes the cover like any ground.
        steady_from_m: where the steady part of the run begins, m: ride measures
            of vibration (absorbed power, ISO 2631 r.m.s.) are rated from there
            on. None for a transient such as an obstacle crossing, which is rated
            by its shock alone.
        obstacle_side: which wheel tracks a bump lies under: ``both`` (across the
            lane, default), ``left`` or ``right`` (the other track is flat; the
            full car's tracks, ``on_side``; ``at_y`` for where each lies).
        right_ground: the ground under the right wheel track where it differs from
            ``ground`` (an ISO road's second track), or None.
        outputs: how the run's rows will be kept, for its memory budget: ``held``
            whole (a ``Result``: every step's rows count) or ``streamed`` block by block
            to a file or a tally (a MuJoCo run holds its ground alone).
    """

    corner: VehicleCorner
    ground: Ground
    distance_m: float
    speed_kmh: float
    snow: SnowCover = field(default_factory=SnowCover)
    profile: ProfileMode = "envelope"
    tire_contact: TireContact = "unilateral"
    dt_s: float = DEFAULT_DT_S
    snow_surface: SnowSurface = "uniform"
    steady_from_m: float | None = None
    obstacle_side: ObstacleSide = "both"
    right_ground: Ground | None = field(default=None, repr=False)
    outputs: Outputs = "held"

    def __post_init__(self) -> None:
        _check_corner(self.corner)
        check_type("snow", self.snow, SnowCover, "a SnowCover (depth 0 for bare ground)")
        check_choice("obstacle_side", self.obstacle_side, OBSTACLE_SIDES)
        if self.obstacle_side != "both" and not isinstance(self.ground, CircularBump):
            raise ParameterError("obstacle_side", self.obstacle_side, "both for grounds other than a bump")
        check_positive("distance_m", self.distance_m)
        check_positive("speed_kmh", self.speed_kmh)
        if self.steady_from_m is not None and not 0.0 <= check_finite("steady_from_m", self.steady_from_m) < (
            self.distance_m
        ):  # else no row is rated
            raise ParameterError("steady_from_m", self.steady_from_m, f"in [0, distance_m = {self.distance_m:g}) m")
        check_choice("tire_contact", self.tire_contact, TIRE_CONTACTS)
        check_positive("dt_s", self.dt_s)
        check_choice("snow_surface", self.snow_surface, SNOW_SURFACES)
        if self.snow_surface != "uniform" and self.surveys_snow:
            raise ParameterError(
                "snow_surface", self.snow_surface, "uniform with a terrain file whose snow depths are surveyed"
            )
        if self.snow_surface == "deposited" and self.profile == "report":
            raise ParameterError("profile", self.profile, "point or envelope with a deposited snow surface")
        limit_s = max_time_step_s(self.corner)
        if self.dt_s > limit_s:
            raise ParameterError(
                "dt_s",
                self.dt_s,
                f"(0, {limit_s:.4g}] s ({STEPS_PER_WHEEL_HOP_PERIOD} steps per wheel-hop period)",
            )
        if self.speed_mps * self.dt_s > MAX_TRAVEL_PER_STEP_M:
            raise ParameterError(
                "speed_kmh",
                self.speed_kmh,
                f"(0, {MAX_TRAVEL_PER_STEP_M / self.dt_s * 3.6:.4g}] km/h at dt_s = {self.dt_s:g} "
                f"(at most {MAX_TRAVEL_PER_STEP_M} m of travel per step)",
            )
        check_choice("outputs", self.outputs, OUTPUTS_KEPT)
        check_memory("dt_s", self.dt_s, self.distance_m, self.speed_kmh, self.dt_s, outputs=self.outputs)
        self.snow_law  # noqa: B018 - validates the density against this tyre
        self._check_survey_densities()
        self.wheel_profile  # noqa: B018 - validates the profile mode for this ground

    @property
    def surveys_snow(self) -> bool:
        """Whether the ground is a survey that measured the snow too (its depths replace the cover's)."""
        return isinstance(self.ground, SurveyedTerrain | SurveyedField) and self.ground.surveys_snow

    @property
    def speed_mps(self) -> float:
        return self.speed_kmh / 3.6

    def _check_survey_densities(self) -> None:
        """Refuse a surveyed density at or above this tyre's effective final density, on every survey line."""
        ground = self.ground
        if isinstance(ground, SurveyedField):
            lines = list(zip(ground.y_m.tolist(), ground.lines, strict=True))
        elif isinstance(ground, SurveyedTerrain):
            lines = [(None, ground)]
        else:
            return
        for y_m, line in lines:
            if line.snow_density_gcc is None:
                continue
            densest = int(np.argmax(line.snow_density_gcc))
            try:
                self._snow_law_of(float(line.snow_depth_m[densest]), float(line.snow_density_gcc[densest]))
            except ParameterError as error:
                # A 2-D survey's lines are regrouped from the file's rows: the point is named by its position.
                where = f"line {densest + 2}" if y_m is None else f"x_m = {line.x_m[densest]:g}, y_m = {y_m:g}"
                raise ParameterError("terrain_file", where, f"snow_density_gcc {error.valid}") from None

    def at_y(self, y_m: float) -> Scenario:
        """The one-track scenario along the line at lateral position ``y_m`` (left +y), m.

        A 2-D survey (``SurveyedField``) gives its survey along that line; a bump on one side (``obstacle_side``)
        lies under y > 0 (left) or y < 0 (right), flat ground elsewhere: at y = 0 exactly, on the boundary
        between the tracks, it belongs to neither and the line is flat; an ISO road's second track
        (``right_ground``) lies under y < 0, ``ground`` under y >= 0. Any other ground is the same at every y:
        this scenario.
        """
        if isinstance(self.ground, SurveyedField):
            return dataclasses.replace(self, ground=self.ground.at_y(y_m))
        if self.right_ground is not None:
            return dataclasses.replace(self, ground=self.right_ground, right_ground=None) if y_m < 0.0 else self
        if (self.obstacle_side == "left" and y_m <= 0.0) or (self.obstacle_side == "right" and y_m >= 0.0):
            return dataclasses.replace(self, ground=FlatGround(), obstacle_side="both")
        return self

    def on_side(self, side: str) -> Scenario:
        """The one-track scenario of the wheels on ``side``: ``left`` and ``right`` are the full car's tracks,
        ``at_y(+-TRACK_Y_M)``; ``both`` (the one track of the quarter- and half-car) is the line y = 0 of a 2-D
        survey and this scenario for any other ground (a one-sided bump included: the model is refused)."""
        check_choice("side", side, OBSTACLE_SIDES)
        if side == "both":
            return self.at_y(0.0) if isinstance(self.ground, SurveyedField) else self
        return self.at_y(TRACK_Y_M if side == "left" else -TRACK_Y_M)

    def surveyed_cover(self, sides: Sequence[str] = ("both",)) -> tuple[np.ndarray, np.ndarray] | None:
        """(virgin snow depth m, initial density g/cm^3) at the survey points of the lines the wheel tracks on
        ``sides`` run on (``on_side``; a model's are ``models.Model.tracks``), one array each; None for a ground
        that is no survey of the snow."""
        if not self.surveys_snow:
            return None
        covers = []
        for side in sides:
            track = self.on_side(side)
            covers.append(track.local_snow(track.ground.x_m))
        return np.concatenate([depth for depth, _ in covers]), np.concatenate([density for _, density in covers])

    @property
    def duration_s(self) -> float:
        return self.distance_m / self.speed_mps

    @property
    def step_count(self) -> int:
        return round(self.duration_s / self.dt_s)

    @functools.cached_property
    def snow_law(self) -> WongSnowLaw:
        return WongSnowLaw.for_corner(self.snow, self.corner)

    @functools.cached_property
    def wheel_profile(self) -> Ground:
        """The ground as this scenario's tyre follows it."""
        return wheel_following(
            self.ground,
            self.profile,
            self.corner.tire_radius_m,
            self.corner.static_tire_deflection_m,
            0.0,
            self.distance_m,
        )

    @property
    def unilateral(self) -> bool:
        return self.tire_contact == "unilateral"

    def local_snow(self, x_m) -> tuple[np.ndarray, np.ndarray]:
        """(virgin snow depth m, initial density g/cm^3) at each x, over the wheel-following profile."""
        x_m = np.asarray(x_m, dtype=float)
        density = np.full(x_m.shape, self.snow.density_gcc)
        if self.surveys_snow:
            surveyed = self.ground.density_gcc(x_m)
            return self.ground.depth_m(x_m), density if surveyed is None else surveyed
        if self.snow_surface == "level":
            return np.maximum(self.snow.depth_m - self.wheel_profile.elevation_m(x_m), 0.0), density
        if self.snow_surface == "deposited" and not self.snow.is_bare:
            surface_m = self.deposited_profile.elevation_m(x_m)
            return np.maximum(surface_m - self.wheel_profile.elevation_m(x_m), 0.0), density
        return np.full(x_m.shape, self.snow.depth_m), density

    def snow_top_m(self, x_m) -> np.ndarray:
        """Height of the virgin snow surface over the ground itself (the ground where bare), m."""
        ground = self.ground.elevation_m(x_m)
        if self.surveys_snow:
            return ground + self.ground.depth_m(x_m)
        if self.snow_surface == "level":
            return np.maximum(ground, self.snow.depth_m)
        if self.snow_surface == "deposited":
            return np.maximum(ground, self.deposited_surface.elevation_m(x_m))
        return ground + self.snow.depth_m

    @functools.cached_property
    def deposited_surface(self) -> DepositedSurface:
        """The ``deposited`` virgin snow surface over the ground: the cover's depth over it, its relief smoothed at
        wavelengths up to about the depth ([F], [G] in ``params``)."""
        sigma_m = GAUSSIAN_SIGMA_PER_CUTOFF * DEPOSITION_CUTOFF_PER_DEPTH * self.snow.depth_m
        return DepositedSurface(self.ground, self.snow.depth_m, sigma_m)

    @functools.cached_property
    def deposited_profile(self) -> Ground:
        """The deposited snow surface as this scenario's tyre follows it (``profile``), as the uniform surface is
        the wheel-following profile raised by the depth: a surface smoothed far below the tyre's own scale gives
        ``uniform``, one smoothed flat gives ``level``."""
        return wheel_following(
            self.deposited_surface,
            self.profile,
            self.corner.tire_radius_m,
            self.corner.static_tire_deflection_m,
            0.0,
            self.distance_m,
        )

    def snow_law_at(self, x_m: float) -> WongSnowLaw:
        """The snow law of the local cover at one position."""
        depth, density = (float(values[0]) for values in self.local_snow(np.array([x_m])))
        return self._snow_law_of(depth, density)

    def _snow_law_of(self, depth_m: float, density_gcc: float) -> WongSnowLaw:
        """The snow law of this cover at another depth and density."""
        return WongSnowLaw.for_corner(
            dataclasses.replace(self.snow, depth_m=depth_m, density_gcc=density_gcc), self.corner
        )

    def track(self, x_m) -> TrackSamples:
        """The virgin surface the tyre meets and the snow law's constants at each x (shape of ``x_m``)."""
        x_m = np.asarray(x_m, dtype=float)
        depth, density = self.local_snow(x_m)
        max_sinkage = wong_max_sinkage_m(depth, density, self.snow_law.final_density_gcc)
        kappa = wong_kappa_per_m(
            self.corner.tire_stiffness_n_per_m, self.corner.contact_area_m2, snow_strength_pa(density)
        )
        return TrackSamples.of(self.wheel_profile.elevation_m(x_m) + depth, max_sinkage, kappa)


@dataclass(frozen=True)
class TrackSamples:
    """The virgin snow surface and the Wong law's constants at sampled positions, each shape (n,).

    Bare positions (z_w = 0) carry kappa = 1 and a zero log term, with which
    ``snow.equilibrium_depth_m`` gives r = 0, so one formula serves snow and bare ground.

    Attributes:
        virgin_surface_m: wheel-following profile plus local snow depth, m.
        max_sinkage_m: z_w, m.
        kappa_per_m: k_u / (A_c P_w), 1/m.
        log_kappa_max_sinkage: ln(kappa z_w).
    """

    virgin_surface_m: np.ndarray
    max_sinkage_m: np.ndarray
    kappa_per_m: np.ndarray
    log_kappa_max_sinkage: np.ndarray

    @classmethod
    def of(cls, virgin_surface_m, max_sinkage_m, kappa_per_m) -> TrackSamples:
        snowy = max_sinkage_m > 0.0
        kappa = np.where(snowy, kappa_per_m, 1.0)
        # math.log on the distinct values: the same rounding as the scalar law's (numpy's log may differ by an ulp).
        products, where = np.unique(kappa * max_sinkage_m, return_inverse=True)
        logs = np.array([math.log(p) if p > 0.0 else 0.0 for p in products])[where.reshape(kappa.shape)]
        return cls(virgin_surface_m, max_sinkage_m, kappa, np.where(snowy, logs, 0.0))


def _check_corner(corner) -> None:
    check_type("corner", corner, VehicleCorner, "a VehicleCorner (snowcontact.vehicle(name))")


def obstacle_scenario(
    corner: VehicleCorner,
    obstacle: str | CircularBump = "bump1",
    speed_kmh: float | None = None,
    run_up_m: float = 5.0,
    run_out_m: float = 5.0,
    **options,
) -> Scenario:
    """A run over flat ground or one bump, leading edge ``run_up_m`` from the start.

    ``speed_kmh`` defaults to the report's test speed of the bump (8 km/h for flat).
    Other keyword options go to ``Scenario``.
    """
    _check_corner(corner)
    # The run must start and end on flat ground for every wheel-following profile,
    # which widens a bump by less than a tyre radius on each side.
    for name, length in (("run_up_m", run_up_m), ("run_out_m", run_out_m)):
        if check_finite(name, length) < corner.tire_radius_m:
            raise ParameterError(name, length, f">= the tyre radius {corner.tire_radius_m:g} m")
    if isinstance(obstacle, CircularBump):
        ground, chord_m = dataclasses.replace(obstacle, leading_edge_m=run_up_m), obstacle.chord_m
        default_speed = DEFAULT_SPEED_KMH
    elif obstacle == "flat":
        ground, chord_m, default_speed = FlatGround(), 0.0, DEFAULT_SPEED_KMH
    else:
        preset = OBSTACLES[check_choice("obstacle", obstacle, ("flat", *OBSTACLES))]
        ground, chord_m = preset.placed(run_up_m), preset.chord_m
        default_speed = preset.test_speed_kmh
    speed_kmh = default_speed if speed_kmh is None else check_positive("speed_kmh", speed_kmh)
    longer, other = ("run_out_m", run_up_m) if run_out_m >= run_up_m else ("run_up_m", run_out_m)
    distance_m = run_up_m + chord_m + run_out_m
    dt_s = options.get("dt_s", DEFAULT_DT_S)
    dt_s, outputs = check_positive("dt_s", dt_s), options.get("outputs", "held")
    check_memory(longer, max(run_up_m, run_out_m), distance_m, speed_kmh, dt_s, other + chord_m, outputs)
    return Scenario(corner=corner, ground=ground, distance_m=distance_m, speed_kmh=speed_kmh, **options)


def survey_scenario(
    corner: VehicleCorner, terrain: SurveyedTerrain | SurveyedField, speed_kmh: float | None = None, **options
):
    """A run over a measured terrain from x = 0 to its last survey point (of a 2-D survey: the last x every line
    reaches, which must also cover x = 0).

    The snow cover gives the reading, memory and (where the survey has none) the
    density; its depth is the survey's deepest point, for what the run reports. A survey of the ground alone
    (``surveys_snow`` false) carries the cover as it is, lying on the ground as ``snow_surface`` says.
    """
    _check_corner(corner)
    lines = terrain.lines if isinstance(terrain, SurveyedField) else (terrain,)
    start_m, end_m = max(float(line.x_m[0]) for line in lines), min(float(line.x_m[-1]) for line in lines)
    if start_m > 0.0 or end_m <= 0.0:
        every = " on every line" if len(lines) > 1 else ""
        raise ParameterError(
            "terrain_file", f"x_m from {start_m:g} to {end_m:g} m{every}", "a survey covering x = 0 and beyond"
        )
    snow = options.pop("snow", SnowCover())
    if terrain.surveys_snow:
        snow = dataclasses.replace(snow, depth_m=max(float(np.max(line.snow_depth_m)) for line in lines))
    speed_kmh = DEFAULT_SPEED_KMH if speed_kmh is None else check_positive("speed_kmh", speed_kmh)
    dt_s = check_positive("dt_s", options.get("dt_s", DEFAULT_DT_S))
    check_memory(
        "terrain_file", f"{end_m:g} m of survey", end_m, speed_kmh, dt_s, outputs=options.get("outputs", "held")
    )
    return Scenario(corner=corner, ground=terrain, distance_m=end_m, speed_kmh=speed_kmh, snow=snow, **options)


def road_scenario(
    corner: VehicleCorner,
    road_class: str = "C",
    length_m: float = 100.0,
    seed: int = 0,
    speed_kmh: float | None = None,
    run_up_m: float = 5.0,
    **options,
) -> Scenario:
    """A run over a random ISO 8608 road of the given class, reproducible by its seed.

    The vehicle starts from static equilibrium on ``run_up_m`` of flat ground; the
    road begins there, level, and is the same road whatever the run-up. Its ride
    measures are rated over the road alone (``steady_from_m``). The full car's right
    wheels run on a second track of the same class (``iso_8608_road(track=1)``).
    """
    _check_corner(corner)
    check_positive("road_length_m", length_m)
    check_non_negative("run_up_m", run_up_m)
    check_seed(seed)
    speed_kmh = DEFAULT_SPEED_KMH if speed_kmh is None else check_positive("speed_kmh", speed_kmh)
    distance_m = run_up_m + length_m
    dt_s, outputs = options.get("dt_s", DEFAULT_DT_S), options.get("outputs", "held")
    check_memory("road_length_m", length_m, distance_m, speed_kmh, dt_s, run_up_m, outputs)
    ground = iso_8608_road(road_class, length_m + 1.0, seed, start_m=run_up_m)
    right = iso_8608_road(road_class, length_m + 1.0, seed, start_m=run_up_m, track=1)  # the full car's right
    return Scenario(
        corner=corner,
        ground=ground,
        distance_m=distance_m,
        speed_kmh=speed_kmh,
        steady_from_m=run_up_m,
        right_ground=right,
        **options,
    )


def chirp_scenario(
    corner: VehicleCorner,
    amplitude_m: float = 0.0254,
    f0_hz: float = 0.0,
    f1_hz: float = 15.0,
    duration_s: float = 60.0,
    speed_kmh: float | None = None,
    **options,
) -> Scenario:
    """The report's chirp study (section 5): a ground input in time over ``duration_s``.

    A ground input in time has no shape for a tyre to envelope: the profile is ``point``.
    """
    _check_corner(corner)
    options.setdefault("profile", "point")
    speed_kmh = DEFAULT_SPEED_KMH if speed_kmh is None else check_positive("speed_kmh", speed_kmh)
    ground = ChirpGround(amplitude_m, f0_hz, f1_hz, duration_s, speed_kmh / 3.6)
    dt_s = check_positive("dt_s", options.get("dt_s", DEFAULT_DT_S))
    outputs = options.get("outputs", "held")
    check_memory("chirp_duration_s", duration_s, duration_s * speed_kmh / 3.6, speed_kmh, dt_s, outputs=outputs)
    highest_hz = 1.0 / (STEPS_PER_WHEEL_HOP_PERIOD * dt_s)
    if max(f0_hz, f1_hz) > highest_hz:
        raise ParameterError(
            "chirp_f1_hz",
            f1_hz,
            f"[0, {highest_hz:g}] Hz at dt_s = {dt_s:g} ({STEPS_PER_WHEEL_HOP_PERIOD} steps per period)",
        )
    return Scenario(
        corner=corner,
        ground=ground,
        distance_m=duration_s * speed_kmh / 3.6,
        speed_kmh=speed_kmh,
        **options,
    )
