"""Ground profiles along the track and the wheel-following profiles a tyre sees.

The terrain knows nothing of vehicles: a ground is a height function of the
distance x along the track, vectorised over x. ``wheel_following`` turns a ground
into the profile a round wheel of a given radius follows ([N] section 6 in ``params``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol, get_args

import numpy as np

from snowcontact.errors import (
    ParameterError,
    check_choice,
    check_finite,
    check_non_negative,
    check_positive,
)
from snowcontact.params import ICE_DENSITY_GCC, MAX_SNOW_DEPTH_M, MIN_SNOW_DENSITY_GCC

if TYPE_CHECKING:
    import trimesh

ProfileMode = Literal["point", "report", "envelope"]
PROFILE_MODES: tuple[str, ...] = get_args(ProfileMode)

BUMP_LENGTH_M = 3.658
"""Length of every table-1 bump across the lane, m (report table 1)."""


class Ground(Protocol):
    """A ground (or wheel-following) profile: height above the datum along x."""

    def elevation_m(self, x_m: np.ndarray) -> np.ndarray:
        """Height at each x (any shape), m."""
        ...


@dataclass(frozen=True)
class FlatGround:
    """Level ground at height 0."""

    def elevation_m(self, x_m):
        return np.zeros_like(np.asarray(x_m, dtype=float))


@dataclass(frozen=True)
class CircularBump:
    """A circular-chord speed bump on flat ground (report table 1).

    Attributes:
        height_m: bump height h, m.
        chord_m: chord length c along the track, m.
        leading_edge_m: x of the bump's leading edge, m.
        length_m: length across the lane, m (only for meshes).
    """

    height_m: float
    chord_m: float
    leading_edge_m: float = 0.0
    length_m: float = BUMP_LENGTH_M

    def __post_init__(self) -> None:
        check_positive("obstacle_height_m", self.height_m)
        check_positive("obstacle_chord_m", self.chord_m)
        check_finite("leading_edge_m", self.leading_edge_m)
        check_positive("obstacle_length_m", self.length_m)
        if self.height_m > self.chord_m / 2:
            raise ParameterError("obstacle_height_m", self.height_m, f"(0, chord/2 = {self.chord_m / 2:g}]")

    @property
    def radius_m(self) -> float:
        """Circle radius r_o = (c^2/4 + h^2) / (2 h), m."""
        return (self.chord_m**2 / 4 + self.height_m**2) / (2 * self.height_m)

    @property
    def centre_m(self) -> float:
        return self.leading_edge_m + self.chord_m / 2

    @property
    def trailing_edge_m(self) -> float:
        return self.leading_edge_m + self.chord_m

    def elevation_m(self, x_m):
        offset = np.asarray(x_m, dtype=float) - self.centre_m
        radius = self.radius_m
        inside = np.abs(offset) < self.chord_m / 2
        arc = np.sqrt(np.maximum(radius**2 - offset**2, 0.0)) - (radius - self.height_m)
        return np.where(inside, np.maximum(arc, 0.0), 0.0)


@dataclass(frozen=True)
class ObstaclePreset:
    """A table-1 bump and the speed it was tested at (report section 2)."""

    height_m: float
    chord_m: float
    test_speed_kmh: float

    def placed(self, leading_edge_m: float) -> CircularBump:
        return CircularBump(self.height_m, self.chord_m, leading_edge_m)


OBSTACLES: dict[str, ObstaclePreset] = {
    "bump1": ObstaclePreset(0.0762, 0.305, 8.0),
    "bump2": ObstaclePreset(0.0476, 0.305, 8.0),
    "bump3": ObstaclePreset(0.0492, 0.914, 16.0),
}
"""Report table 1 (cm converted to m) with the test speeds of section 2."""


@dataclass(frozen=True)
class ChirpGround:
    """A linear chirp ground input in time, laid along the track at constant speed.

    z(t) = A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))) for 0 <= t <= T, t = x / v
    (report section 5); 0 outside.

    Attributes:
        amplitude_m: A, m.
        f0_hz, f1_hz: start and end frequency, Hz.
        duration_s: T, s.
        speed_mps: forward speed that maps time to x, m/s.
    """

    amplitude_m: float = 0.0254
    f0_hz: float = 0.0
    f1_hz: float = 15.0
    duration_s: float = 60.0
    speed_mps: float = 1.0

    def __post_init__(self) -> None:
        check_positive("chirp_amplitude_m", self.amplitude_m)
        check_non_negative("chirp_f0_hz", self.f0_hz)
        check_positive("chirp_f1_hz", self.f1_hz)
        check_positive("chirp_duration_s", self.duration_s)
        check_positive("speed_mps", self.speed_mps)

    def elevation_m(self, x_m):
        time_s = np.asarray(x_m, dtype=float) / self.speed_mps
        # phi = -90 deg turns scipy's cosine chirp into the report's sine.
        from scipy.signal import chirp  # here: scipy.signal takes most of a second to import

        wave = chirp(time_s, self.f0_hz, self.duration_s, self.f1_hz, method="linear", phi=-90)
        return np.where((time_s >= 0) & (time_s <= self.duration_s), self.amplitude_m * wave, 0.0)

    def frequency_hz(self, time_s: float) -> float:
        """Instantaneous frequency at time t, f0 + (f1 - f0) t / T, Hz."""
        return self.f0_hz + (self.f1_hz - self.f0_hz) * min(max(time_s, 0.0), self.duration_s) / self.duration_s


@dataclass(frozen=True)
class SampledGround:
    """A ground known on a regular grid, linear between samples, flat beyond.

    Attributes:
        start_m: x of the first sample, m.
        spacing_m: sample spacing, m.
        heights_m: samples, m, shape (n,).
    """

    start_m: float
    spacing_m: float
    heights_m: np.ndarray = field(repr=False)

    def elevation_m(self, x_m):
        x_m = np.asarray(x_m, dtype=float)
        if x_m.size == 0:
            return np.zeros_like(x_m)
        # Only the samples the query spans (a long road's grid would be rebuilt whole at every call): np.interp
        # on them gives what it gives on all of them, the ends included (flat beyond).
        last = self.heights_m.size - 1
        low = min(max(math.floor((float(np.min(x_m)) - self.start_m) / self.spacing_m), 0), last)
        high = min(max(math.ceil((float(np.max(x_m)) - self.start_m) / self.spacing_m), 0), last)
        samples = np.arange(low, high + 1)
        return np.interp(x_m, self.start_m + self.spacing_m * samples, self.heights_m[low : high + 1])


ISO_8608_CLASSES = "ABCDEFGH"
ISO_8608_REFERENCE_FREQUENCY_CYCLES_PER_M = 0.1
ISO_8608_BAND_CYCLES_PER_M = (0.011, 2.83)
"""Spatial frequency band of ISO 8608's classification, cycles/m."""


def iso_8608_reference_psd_m3(road_class: str) -> float:
    """G_d(n0 = 0.1 cycles/m) of an ISO 8608 class (geometric mean), m^3.

    Class A is 16e-6 m^3 and each later class is 4 times the one before
    ([N] section 9 in ``params``).
    """
    road_class = check_choice("road_class", road_class, ISO_8608_CLASSES)
    return 16e-6 * 4.0 ** ISO_8608_CLASSES.index(road_class)


def check_seed(seed: int) -> None:
    """Refuse a road seed that is not a whole number >= 0 (numpy's generators take no other)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("road_seed", seed, "an integer >= 0")


def iso_8608_road(
    road_class: str, length_m: float, seed: int, spacing_m: float = 0.01, start_m: float = 0.0, track: int = 0
) -> SampledGround:
    """A random road of an ISO 8608 class, waviness 2, seeded.

    A sum of cosines at the FFT frequencies of the sampled length (rounded up to
    one the FFT factors well) with random phases and amplitudes sqrt(2 G_d(n) dn),
    restricted to the ISO band, so the road's variance equals the integral of G_d
    over the band. ``track`` 0 is the
    (left) wheel track; another track of the same seed has independent phases
    (assumption: no coherence between the tracks, which a real road has at long
    wavelengths, so the model overstates roll input there).
    """
    reference_psd = iso_8608_reference_psd_m3(road_class)
    check_positive("road_length_m", length_m)
    check_positive("road_spacing_m", spacing_m)
    check_seed(seed)
    count = math.ceil(length_m / spacing_m) + 1
    # The road is the first ``count`` samples of a periodic one of a length the FFT factors well: a length with
    # large prime factors (a million samples, say) costs the FFT several times the road's memory.
    import scipy.fft

    period = scipy.fft.next_fast_len(count, real=True)
    frequencies = np.fft.rfftfreq(period, d=spacing_m)
    step = frequencies[1]
    low, high = ISO_8608_BAND_CYCLES_PER_M
    # The band is a few % of the frequencies: the arithmetic on it alone keeps a long road's peak memory down.
    band = np.flatnonzero((frequencies >= low) & (frequencies <= high))
    n0 = ISO_8608_REFERENCE_FREQUENCY_CYCLES_PER_M
    psd = reference_psd * (frequencies[band] / n0) ** -2.0
    generator = np.random.default_rng(seed if track == 0 else [seed, track])
    phases = generator.uniform(0.0, 2 * np.pi, frequencies.size)[band]
    coefficients = np.zeros(frequencies.size, dtype=complex)
    del frequencies
    coefficients[band] = np.sqrt(2 * psd * step) / 2 * np.exp(1j * phases) * period
    heights = np.fft.irfft(coefficients, n=period)[:count].copy()
    del coefficients
    heights -= heights[0]
    return SampledGround(start_m, spacing_m, heights)


# -- wheel-following profiles -------------------------------------------------


@dataclass(frozen=True)
class BumpEnvelope:
    """Exact profile followed by a rigid circle rolling over a circular bump.

    The wheel centre rides at the highest of: the flat ground, the bump arc
    offset by the wheel radius (while the contact is on the arc) and a circle
    around each bump edge. The profile is that locus minus the radius: it keeps
    the bump's full height and widens it by about the wheel radius.

    Attributes:
        bump: the ground bump.
        wheel_radius_m: radius of the rolling circle (loaded radius), m.
    """

    bump: CircularBump
    wheel_radius_m: float

    def elevation_m(self, x_m):
        x_m = np.asarray(x_m, dtype=float)
        radius, bump = self.wheel_radius_m, self.bump
        centre_heights = [np.full_like(x_m, radius)]
        offset = x_m - bump.centre_m
        reach = radius + bump.radius_m
        on_arc = np.abs(offset) / reach <= (bump.chord_m / 2) / bump.radius_m
        arc = (bump.height_m - bump.radius_m) + np.sqrt(np.maximum(reach**2 - offset**2, 0.0))
        centre_heights.append(np.where(on_arc, arc, -np.inf))
        for edge in (bump.leading_edge_m, bump.trailing_edge_m):
            distance = x_m - edge
            corner = np.sqrt(np.maximum(radius**2 - distance**2, 0.0))
            centre_heights.append(np.where(np.abs(distance) <= radius, corner, -np.inf))
        return np.maximum.reduce(centre_heights) - radius


@dataclass(frozen=True)
class SampledEnvelope:
    """The rigid-wheel envelope of any ground on a grid (exact up to the grid), computed where it is asked for.

    Node k at ``start_m + k spacing_m`` holds the highest centre of a wheel touching the ground sampled on the
    same grid, less the radius; linear between nodes, flat beyond the first and last node. A query computes
    the nodes it spans only, each the same whatever the query, so a long route's profile takes constant memory.

    Attributes:
        ground: the ground.
        wheel_radius_m: radius of the rolling circle (loaded radius), m.
        start_m, end_m: x range of the nodes, m.
        spacing_m: node spacing, m.
    """

    ground: Ground
    wheel_radius_m: float
    start_m: float
    end_m: float
    spacing_m: float = 5e-4

    def elevation_m(self, x_m):
        x_m = np.asarray(x_m, dtype=float)
        if x_m.size == 0:
            return np.zeros_like(x_m)
        last_node = math.floor((self.end_m - self.start_m) / self.spacing_m)
        low = min(max(math.floor((float(np.min(x_m)) - self.start_m) / self.spacing_m), 0), last_node)
        high = min(max(math.ceil((float(np.max(x_m)) - self.start_m) / self.spacing_m), 0), last_node)
        nodes = np.arange(low, high + 1)
        return np.interp(x_m, self.start_m + self.spacing_m * nodes, self._nodes_m(low, high))

    def _nodes_m(self, low: int, high: int) -> np.ndarray:
        """The envelope at nodes low ... high, m."""
        radius, spacing = self.wheel_radius_m, self.spacing_m
        reach = int(radius / spacing)
        heights = self.ground.elevation_m(self.start_m + spacing * np.arange(low - reach, high + reach + 1))
        count = high - low + 1
        centre = np.full(count, -np.inf)
        for shift in range(-reach, reach + 1):
            lift = math.sqrt(max(radius**2 - (shift * spacing) ** 2, 0.0))
            np.maximum(centre, heights[reach + shift : reach + shift + count] + lift, out=centre)
        return centre - radius


DEPOSITED_SAMPLES_PER_SIGMA = 8
"""Samples of a deposited surface per standard deviation of its smoothing (numerics: linear interpolation between
them is then within 0.1 % of the Gaussian's own peak)."""
DEPOSITED_MIN_SPACING_M = 0.25e-3
"""Finest spacing of a deposited surface's samples, m (half the track's 0.5 mm: thinner snow smooths less than the
track resolves)."""
DEPOSITED_TRUNCATE_SIGMAS = 5.0
"""A deposited surface's Gaussian is cut at this many standard deviations (its weight beyond: 6e-7)."""


@dataclass(frozen=True, eq=False)
class DepositedSurface:
    """The virgin surface of snow that fell on a ground without wind: the ground raised by the depth, its relief
    smoothed by a Gaussian of standard deviation ``sigma_m`` (``params``: [F], [G]); a ground, vectorised over x.

    A query samples the ground at whole multiples of the spacing, reaching past the kernel, so that every query
    gives a position the same value whatever else it asks for, in memory that grows with the span of the query.

    Attributes:
        ground: the ground the snow fell on.
        depth_m: depth of the snowfall, m (the surface's mean height above the ground).
        sigma_m: standard deviation of the smoothing, m (0: the ground raised by the depth).
    """

    ground: Ground
    depth_m: float
    sigma_m: float

    def elevation_m(self, x_m):
        from scipy.ndimage import gaussian_filter1d

        x_m = np.asarray(x_m, dtype=float)
        if x_m.size == 0 or self.sigma_m == 0.0:
            return self.ground.elevation_m(x_m) + self.depth_m
        spacing_m = max(self.sigma_m / DEPOSITED_SAMPLES_PER_SIGMA, DEPOSITED_MIN_SPACING_M)
        reach = math.ceil(DEPOSITED_TRUNCATE_SIGMAS * self.sigma_m / spacing_m) + 1
        first = math.floor(float(np.min(x_m)) / spacing_m) - reach
        last = math.ceil(float(np.max(x_m)) / spacing_m) + reach
        grid_x_m = spacing_m * np.arange(first, last + 1)
        smoothed_m = gaussian_filter1d(
            self.ground.elevation_m(grid_x_m), self.sigma_m / spacing_m, truncate=DEPOSITED_TRUNCATE_SIGMAS
        )
        return np.interp(x_m, grid_x_m, smoothed_m) + self.depth_m


def sampled_envelope(
    ground: Ground, wheel_radius_m: float, start_m: float, end_m: float, spacing_m: float = 5e-4
) -> SampledEnvelope:
    """The rigid-wheel envelope of any ground on a grid (exact up to the grid)."""
    return SampledEnvelope(ground, wheel_radius_m, start_m, end_m, spacing_m)


def report_modified_bump(bump: CircularBump, tire_radius_m: float, deflection_m: float) -> CircularBump:
    """The report's wheel-following bump, eqs. 11-14, read against the geometry.

    Tyre centre on flat ground at r_t - dr, bump circle centre at h - r_o. At
    first contact the centres are r_t + r_o apart and HO = r_t + r_o - dr - h
    apart vertically (eq. 11), so the tyre centre is OG (eq. 12) ahead of the
    bump centre: the modified half chord. The line of centres is beta above the
    horizontal (eq. 13) and the modified height is the bump top above the
    tangent point, h_m = r_o (1 - sin beta) (eq. 14).
    """
    reach = tire_radius_m + bump.radius_m
    vertical = reach - deflection_m - bump.height_m
    half_chord = math.sqrt(reach**2 - vertical**2)
    # On a wide, low bump the tangent point of eq. 14 falls below the ground (the
    # tyre first meets the edge): h_m would exceed h, so keep the bump's own height.
    height = min(bump.radius_m * (1.0 - vertical / reach), bump.height_m)
    return CircularBump(height, 2 * half_chord, bump.centre_m - half_chord, bump.length_m)


def wheel_following(
    ground: Ground,
    mode: str,
    tire_radius_m: float,
    deflection_m: float,
    start_m: float,
    end_m: float,
) -> Ground:
    """The profile a tyre follows on ``ground`` in one of the three modes.

    Args:
        ground: the ground.
        mode: ``point`` (the ground itself), ``report`` (eqs. 11-14, bumps only)
            or ``envelope`` (exact rigid-wheel locus).
        tire_radius_m: unloaded radius r_t, m.
        deflection_m: static tyre deflection dr, m; the rolling radius is r_t - dr.
        start_m, end_m: x range the profile is needed over (sampled envelopes).
    """
    check_choice("profile", mode, PROFILE_MODES)
    if mode == "point" or isinstance(ground, FlatGround):
        return ground
    if isinstance(ground, CircularBump):
        if mode == "report":
            return report_modified_bump(ground, tire_radius_m, deflection_m)
        return BumpEnvelope(ground, tire_radius_m - deflection_m)
    if mode == "report":
        raise ParameterError("profile", mode, "point or envelope for a ground that is not a bump")
    return sampled_envelope(ground, tire_radius_m - deflection_m, start_m, end_m)


def bump_mesh(bump: CircularBump, arc_segments: int = 48) -> trimesh.Trimesh:
    """A circular-chord prism centred on the bump centre, base at z = 0, across y."""
    import trimesh  # MJCF meshes and recordings only: the analytic model does not load it

    half_angle = math.asin((bump.chord_m / 2) / bump.radius_m)
    angles = np.linspace(-half_angle, half_angle, arc_segments + 1)
    section_x = bump.radius_m * np.sin(angles)
    section_z = np.maximum(bump.radius_m * np.cos(angles) - (bump.radius_m - bump.height_m), 0.0)
    count = section_x.size
    half_length = bump.length_m / 2
    vertices = np.concatenate(
        [
            np.column_stack([section_x, np.full(count, -half_length), section_z]),
            np.column_stack([section_x, np.full(count, half_length), section_z]),
        ]
    )
    faces = []
    for i in range(count):  # sides, including the base from the last point to the first
        j = (i + 1) % count
        faces += [[i, j, count + j], [i, count + j, count + i]]
    for i in range(1, count - 1):  # end caps, fans from the first point
        faces += [[0, i + 1, i], [count, count + i, count + i + 1]]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


@dataclass(frozen=True, eq=False)
class SurveyedTerrain:
    """A measured terrain along the track (a probe or lidar survey): ground and snow per position.

    Linear between survey points, held at the end values beyond them. It is the
    run's ground; its snow depth and density, where it surveyed them, replace the cover's.

    Attributes:
        x_m: survey positions, strictly increasing, m, shape (n,).
        ground_m: ground height, m, shape (n,).
        snow_depth_m: virgin snow depth over the ground, m, shape (n,), or None: a survey of the ground alone, on
            which the run's cover lies as its ``snow_surface`` says.
        snow_density_gcc: initial snow density, g/cm^3, shape (n,), or None (the cover's).
    """

    x_m: np.ndarray = field(repr=False)
    ground_m: np.ndarray = field(repr=False)
    snow_depth_m: np.ndarray | None = field(repr=False)
    snow_density_gcc: np.ndarray | None = field(default=None, repr=False)

    @property
    def surveys_snow(self) -> bool:
        """Whether the survey measured the snow (else the ground only)."""
        return self.snow_depth_m is not None

    def elevation_m(self, x_m):
        return np.interp(x_m, self.x_m, self.ground_m)

    def depth_m(self, x_m) -> np.ndarray:
        return np.interp(x_m, self.x_m, self.snow_depth_m)

    def density_gcc(self, x_m) -> np.ndarray | None:
        return None if self.snow_density_gcc is None else np.interp(x_m, self.x_m, self.snow_density_gcc)


@dataclass(frozen=True, eq=False)
class SurveyedField:
    """A measured terrain over the lane: survey lines along x at several lateral positions y (left +y).

    Between two neighbouring lines the survey is linear in y, each line interpolated onto the union of the two
    lines' x; beyond the outermost lines it is held at them (``at_y``). Where a one-track model (quarter- and
    half-car) uses its ground, it is the centre line ``at_y(0.0)``: ``x_m``, ``ground_m``, ``snow_depth_m``,
    ``snow_density_gcc``, ``elevation_m``, ``depth_m`` and ``density_gcc`` are the centre line's. The full car's
    tracks run on their own lines (``Scenario.at_y``).

    Attributes:
        y_m: the lines' lateral positions, strictly increasing, m, shape (lines,).
        lines: the survey along each line, in the order of ``y_m``; all with densities or none.
    """

    y_m: np.ndarray = field(repr=False)
    lines: tuple[SurveyedTerrain, ...] = field(repr=False)

    def __post_init__(self) -> None:
        y_m = np.asarray(self.y_m, dtype=float)
        if y_m.ndim != 1 or y_m.size < 2 or y_m.size != len(self.lines):
            raise ParameterError("y_m", f"{y_m.size} positions for {len(self.lines)} lines", "one per line, >= 2")
        if not np.all(np.isfinite(y_m)) or np.any(np.diff(y_m) <= 0.0):
            raise ParameterError("y_m", y_m.tolist(), "finite and strictly increasing")
        if len({line.snow_density_gcc is None for line in self.lines}) > 1:
            raise ParameterError("lines", "densities on some lines only", "snow_density_gcc on every line or none")
        if len({line.surveys_snow for line in self.lines}) > 1:
            raise ParameterError("lines", "snow depths on some lines only", "snow_depth_m on every line or none")
        object.__setattr__(self, "y_m", y_m)

    def at_y(self, y_m: float) -> SurveyedTerrain:
        """The survey along the line at lateral position ``y_m`` (left +y), m: a line itself where there is one,
        linear in y between the two lines around it, the outermost line beyond them."""
        y = float(check_finite("y_m", y_m))
        ys = self.y_m
        if y <= ys[0]:
            return self.lines[0]
        if y >= ys[-1]:
            return self.lines[-1]
        upper = int(np.searchsorted(ys, y, side="right"))  # ys[upper - 1] <= y < ys[upper]
        if ys[upper - 1] == y:
            return self.lines[upper - 1]
        below, above = self.lines[upper - 1], self.lines[upper]
        weight = (y - ys[upper - 1]) / (ys[upper] - ys[upper - 1])
        x_m = np.union1d(below.x_m, above.x_m)

        def blend(values_below: np.ndarray, values_above: np.ndarray) -> np.ndarray:
            low, high = np.interp(x_m, below.x_m, values_below), np.interp(x_m, above.x_m, values_above)
            return low + weight * (high - low)  # exactly the line where both lines are the same

        density = None
        if below.snow_density_gcc is not None:
            density = blend(below.snow_density_gcc, above.snow_density_gcc)
        depth = blend(below.snow_depth_m, above.snow_depth_m) if below.surveys_snow else None
        return SurveyedTerrain(x_m, blend(below.ground_m, above.ground_m), depth, density)

    @functools.cached_property
    def centre(self) -> SurveyedTerrain:
        """The survey along y = 0, the one-track models' line."""
        return self.at_y(0.0)

    @property
    def x_m(self) -> np.ndarray:
        return self.centre.x_m

    @property
    def ground_m(self) -> np.ndarray:
        return self.centre.ground_m

    @property
    def snow_depth_m(self) -> np.ndarray | None:
        return self.centre.snow_depth_m

    @property
    def surveys_snow(self) -> bool:
        return self.lines[0].surveys_snow

    @property
    def snow_density_gcc(self) -> np.ndarray | None:
        return self.centre.snow_density_gcc

    def elevation_m(self, x_m):
        return self.centre.elevation_m(x_m)

    def depth_m(self, x_m) -> np.ndarray:
        return self.centre.depth_m(x_m)

    def density_gcc(self, x_m) -> np.ndarray | None:
        return self.centre.density_gcc(x_m)


SURVEY_COLUMNS = ("x_m", "ground_m")
"""The columns every terrain file has; ``snow_depth_m`` (then also ``snow_density_gcc``) and ``y_m`` are optional."""
SURVEY_GAP_M = 0.5
"""Longest accepted distance between survey points (assumption: beyond it the line between them is a guess)."""
SURVEY_LINE_GAP_M = 0.5
"""Longest accepted distance in y between neighbouring survey lines of a 2-D survey, m (assumption: the same
bound as along the track; lines farther apart than that leave more than a tyre width, 0.32 m, between them
unmeasured, and the lateral interpolation across it a guess)."""


def read_terrain_file(path) -> SurveyedTerrain | SurveyedField:
    """A terrain CSV with columns ``x_m, ground_m`` and optionally ``snow_depth_m``, ``snow_density_gcc`` and ``y_m``.

    Without ``snow_depth_m`` it is a survey of the ground alone (a density column then needs a depth column).
    Without ``y_m`` the rows are one survey line along the track (a ``SurveyedTerrain``). With it, the rows of each
    distinct y are one line (in their order in the file; the lines in any order), at least 2 lines at most
    ``SURVEY_LINE_GAP_M`` apart: a ``SurveyedField``. An empty density cell is no density there: a line has a
    density at every point or at none, and so do the lines.

    Raises ``ParameterError`` (named ``terrain_file``) for a missing file or column,
    a non-number, NaN, unsorted x, a gap over ``SURVEY_GAP_M``, a negative depth
    or density, naming the row; and for a 2-D survey, a line of one point, a single line, lines too far apart or
    densities on some lines only.
    """
    import csv

    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:  # -sig: spreadsheets write a BOM
            reader = csv.reader(handle)
            header = [name.strip() for name in next(reader, [])]
            rows = [dict(zip(header, (value.strip() for value in row), strict=False)) for row in reader if row]
    except OSError as error:
        raise ParameterError("terrain_file", str(path), f"a readable CSV file ({error.strerror})") from None
    except (UnicodeDecodeError, csv.Error) as error:
        raise ParameterError("terrain_file", str(path), f"a UTF-8 CSV text file ({type(error).__name__})") from None
    known = (*SURVEY_COLUMNS, "snow_depth_m", "snow_density_gcc", "y_m")
    unknown = [name for name in header if name not in known]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if unknown or repeated:
        what = f"unknown column {', '.join(unknown)}" if unknown else f"column {', '.join(repeated)} twice"
        raise ParameterError(
            "terrain_file", str(path), f"a CSV whose columns are each one of {', '.join(known)} ({what})"
        )
    missing = [name for name in SURVEY_COLUMNS if name not in header]
    if "snow_density_gcc" in header and "snow_depth_m" not in header:
        missing.append("snow_depth_m, which snow_density_gcc needs")
    if missing or len(rows) < 2:
        raise ParameterError(
            "terrain_file",
            str(path),
            "a CSV of at least 2 rows with columns x_m, ground_m [, snow_depth_m [, snow_density_gcc]] [, y_m] "
            f"(missing: {', '.join(missing) or 'rows'})",
        )
    lateral = "y_m" in header
    names = [name for name in known if name in header]
    values = np.empty((len(rows), len(names)))
    for row_number, row in enumerate(rows, start=2):  # the header is line 1
        for column, name in enumerate(names):
            text = row.get(name)
            if lateral and name == "snow_density_gcc" and text == "":
                values[row_number - 2, column] = np.nan  # no density at this point (a 2-D survey's line without)
                continue
            try:
                values[row_number - 2, column] = float(text)
            except (TypeError, ValueError):
                raise ParameterError("terrain_file", f"{path}:{row_number}", f"a number in column {name}") from None
    for column, name in enumerate(names):
        column_values = values[:, column]
        if lateral and name == "snow_density_gcc":
            empty = np.array([row.get(name) == "" for row in rows])
            column_values = np.where(empty, MIN_SNOW_DENSITY_GCC, column_values)  # checked below, by line
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(column_values)
            if name == "snow_depth_m":
                bad |= (column_values < 0.0) | (column_values > MAX_SNOW_DEPTH_M)
            elif name == "snow_density_gcc":
                bad |= (column_values < MIN_SNOW_DENSITY_GCC) | (column_values >= ICE_DENSITY_GCC)
        if np.any(bad):
            line = int(np.argmax(bad)) + 2
            valid = {  # the bounds of SnowCover's, here naming the file's line
                "snow_depth_m": f"a depth in [0, {MAX_SNOW_DEPTH_M:g}] m",
                "snow_density_gcc": f"a density in [{MIN_SNOW_DENSITY_GCC:g}, {ICE_DENSITY_GCC:g}) g/cm^3",
            }
            raise ParameterError("terrain_file", f"{path}:{line}", f"{valid.get(name, 'a finite number')} in {name}")
    csv_lines = np.arange(2, len(rows) + 2)
    columns = {name: values[:, index] for index, name in enumerate(names)}
    if not lateral:
        _check_survey_line(path, columns["x_m"], csv_lines)
        return SurveyedTerrain(
            columns["x_m"], columns["ground_m"], columns.get("snow_depth_m"), columns.get("snow_density_gcc")
        )
    return _survey_field(path, columns, csv_lines)


def _check_survey_line(path, x_m: np.ndarray, csv_lines: np.ndarray) -> None:
    """Refuse unsorted x or a gap over ``SURVEY_GAP_M`` along one survey line, naming the CSV line."""
    steps = np.diff(x_m)
    if np.any(steps <= 0.0):
        line = int(csv_lines[int(np.argmax(steps <= 0.0)) + 1])
        raise ParameterError("terrain_file", f"{path}:{line}", "x_m strictly increasing")
    if np.any(steps > SURVEY_GAP_M):
        line = int(csv_lines[int(np.argmax(steps > SURVEY_GAP_M)) + 1])
        raise ParameterError("terrain_file", f"{path}:{line}", f"survey points at most {SURVEY_GAP_M:g} m apart")


def _survey_field(path, columns: dict[str, np.ndarray], csv_lines: np.ndarray) -> SurveyedField:
    """The checked lines of a 2-D survey: ``columns`` are the file's, by name."""
    y_column = columns["y_m"]
    positions = np.unique(y_column)
    if positions.size < 2:
        raise ParameterError(
            "terrain_file", str(path), f"a 2-D survey of at least 2 distinct y_m (all rows at y_m = {positions[0]:g})"
        )
    gaps = np.diff(positions)
    if np.any(gaps > SURVEY_LINE_GAP_M):
        wide = int(np.argmax(gaps > SURVEY_LINE_GAP_M))
        line = int(csv_lines[np.argmax(y_column == positions[wide + 1])])
        raise ParameterError(
            "terrain_file",
            f"{path}:{line}",
            f"survey lines at most {SURVEY_LINE_GAP_M:g} m apart in y_m "
            f"(none between y_m = {positions[wide]:g} and {positions[wide + 1]:g})",
        )
    lines, without_density = [], []
    for y in positions:
        rows = np.flatnonzero(y_column == y)
        if rows.size < 2:
            raise ParameterError("terrain_file", f"{path}:{csv_lines[rows[0]]}", f"at least 2 rows at y_m = {y:g}")
        _check_survey_line(path, columns["x_m"][rows], csv_lines[rows])
        density = None
        if "snow_density_gcc" in columns:
            empty = np.isnan(columns["snow_density_gcc"][rows])
            if np.any(empty) and not np.all(empty):
                line = int(csv_lines[rows[int(np.argmax(empty))]])
                raise ParameterError(
                    "terrain_file",
                    f"{path}:{line}",
                    f"a number in column snow_density_gcc (a line has a density at every point or none; y_m = {y:g})",
                )
            density = None if np.all(empty) else columns["snow_density_gcc"][rows]
        if density is None:
            without_density.append(int(csv_lines[rows[0]]))
        depth = columns["snow_depth_m"][rows] if "snow_depth_m" in columns else None
        lines.append(SurveyedTerrain(columns["x_m"][rows], columns["ground_m"][rows], depth, density))
    if without_density and len(without_density) < len(lines):
        raise ParameterError(
            "terrain_file",
            f"{path}:{without_density[0]}",
            "snow_density_gcc on every survey line or on none (it is a column; this line has none)",
        )
    return SurveyedField(positions, tuple(lines))
