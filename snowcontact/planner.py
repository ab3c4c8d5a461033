"""Speed limits for path planners: how fast may a vehicle cross an obstacle or drive a road?

For one obstacle (or road) and snow cover, the speed limit is the highest speed
below which every speed keeps the body off the snow (not high-centred), the NRMM
seat shock (peak seat acceleration after the 30 Hz low-pass) under its limit,
on a road the absorbed power under its limit, and, if asked, the wheels on the
ground, and a driven vehicle must get through (not stuck). A high-centred vehicle
has no acceptable speed. It is
found by a scan (the response is not monotone in speed: resonances) followed by
bisection to the requested resolution. Defined by the first crossing, it never
decreases when the acceleration limit is raised.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from snowcontact.errors import ParameterError, check_positive, check_type
from snowcontact.ride import ABSORBED_POWER_LIMIT_W, SHOCK_LIMIT_G, CrossingMetrics
from snowcontact.run_spec import RunSpec
from snowcontact.validity import validity_warnings

SCAN_STEP_KMH = 2.0
DEFAULT_MIN_SPEED_KMH = 1.0
DEFAULT_MAX_SPEED_KMH = 60.0
RESOLUTION_KMH = 0.1


@dataclass(frozen=True)
class SpeedLimit:
    """The speed limit of one case.

    Attributes:
        speed_limit_kmh: highest acceptable speed found, km/h (``min_speed_kmh``
            if even that fails, then ``acceptable`` is False).
        limited_by: the criterion that limits it: what stopped a stuck vehicle (``driveline``, ``belly``,
            ``traction``: ``ride.stop_cause``), ``high_centred``, ``shock``,
            ``absorbed_power``, ``lift_off``, or ``none`` (acceptable up to the
            maximum speed searched).
        acceptable: False when even ``min_speed_kmh`` fails ``limited_by``.
        metrics: metrics of the run at the limit.
        warnings: validity warnings of the run at the limit (``validity``).
    """

    speed_limit_kmh: float
    limited_by: str
    acceptable: bool
    metrics: CrossingMetrics
    warnings: tuple[str, ...] = ()

    def row(self, spec: RunSpec) -> dict:
        """The table row: the case's settings (its speed is searched), the limit and why, the metrics at it."""
        settings = {k: v for k, v in asdict(spec).items() if k != "speed_kmh"}
        return {
            **settings,
            "speed_limit_kmh": self.speed_limit_kmh if self.acceptable else 0.0,
            "acceptable": self.acceptable,
            "limited_by": self.limited_by,
            **{f"at_limit_{name}": value for name, value in self.metrics.as_dict().items()},
            "warnings": "; ".join(self.warnings),
        }


def _failure(
    metrics: CrossingMetrics, accel_limit_g: float, absorbed_power_limit_w: float, require_contact: bool
) -> str | None:
    if not metrics.crossed:  # what stopped it: the driveline, the belly on the snow or traction
        return metrics.stopped_by or "stuck"
    if metrics.high_centred:
        return "high_centred"
    if metrics.peak_shock_g >= accel_limit_g:
        return "shock"
    if metrics.absorbed_power_w is not None and metrics.absorbed_power_w >= absorbed_power_limit_w:
        return "absorbed_power"
    if require_contact and metrics.min_normal_force_n <= 0.0:
        return "lift_off"
    return None


def check_search(
    accel_limit_g: float,
    min_speed_kmh: float,
    max_speed_kmh: float,
    resolution_kmh: float = RESOLUTION_KMH,
    absorbed_power_limit_w: float = ABSORBED_POWER_LIMIT_W,
) -> None:
    """Refuse limits and a speed range a search cannot have."""
    check_positive("accel_limit_g", accel_limit_g)
    check_positive("absorbed_power_limit_w", absorbed_power_limit_w)
    check_positive("min_speed_kmh", min_speed_kmh)
    check_positive("max_speed_kmh", max_speed_kmh)
    check_positive("resolution_kmh", resolution_kmh)
    if max_speed_kmh <= min_speed_kmh:
        raise ParameterError("max_speed_kmh", max_speed_kmh, f"> min_speed_kmh = {min_speed_kmh:g}")


def speed_limits(
    specs: Sequence[RunSpec],
    accel_limit_g: float = SHOCK_LIMIT_G,
    require_contact: bool = False,
    min_speed_kmh: float = DEFAULT_MIN_SPEED_KMH,
    max_speed_kmh: float = DEFAULT_MAX_SPEED_KMH,
    resolution_kmh: float = RESOLUTION_KMH,
    absorbed_power_limit_w: float = ABSORBED_POWER_LIMIT_W,
    progress=None,
) -> list[SpeedLimit]:
    """The speed limit of each case (``speed_limit``), every case and both ends of the range checked before any
    run; ``progress(done, total)`` after each case."""
    check_search(accel_limit_g, min_speed_kmh, max_speed_kmh, resolution_kmh, absorbed_power_limit_w)
    if not isinstance(specs, Sequence) or not all(isinstance(spec, RunSpec) for spec in specs):
        raise ParameterError("specs", specs, "a sequence of RunSpec, one per case")
    for spec in specs:  # the fastest run searched must be a valid run too
        for speed_kmh in (min_speed_kmh, max_speed_kmh):
            try:
                replace(spec, speed_kmh=speed_kmh).resolve("streamed")
            except ParameterError as error:
                name = "max_speed_kmh" if speed_kmh == max_speed_kmh else "min_speed_kmh"
                raise ParameterError(name, speed_kmh, f"a speed every case accepts: {error}") from None
    limits = []
    for spec in specs:
        if progress is not None:
            progress(len(limits), len(specs))
        limits.append(
            speed_limit(
                spec,
                accel_limit_g,
                require_contact,
                min_speed_kmh,
                max_speed_kmh,
                resolution_kmh,
                absorbed_power_limit_w,
            )
        )
    if progress is not None:
        progress(len(limits), len(specs))
    return limits


def speed_limit(
    spec: RunSpec,
    accel_limit_g: float = SHOCK_LIMIT_G,
    require_contact: bool = False,
    min_speed_kmh: float = DEFAULT_MIN_SPEED_KMH,
    max_speed_kmh: float = DEFAULT_MAX_SPEED_KMH,
    resolution_kmh: float = RESOLUTION_KMH,
    absorbed_power_limit_w: float = ABSORBED_POWER_LIMIT_W,
) -> SpeedLimit:
    """Highest speed (within ``resolution_kmh``) keeping the run acceptable."""
    check_type("spec", spec, RunSpec, "a RunSpec (its speed_kmh is searched)")
    check_search(accel_limit_g, min_speed_kmh, max_speed_kmh, resolution_kmh, absorbed_power_limit_w)

    cache: dict[float, tuple[CrossingMetrics, tuple[str, ...]]] = {}

    def evaluate(speed_kmh: float) -> tuple[str | None, CrossingMetrics]:
        speed_kmh = round(speed_kmh, 6)
        if speed_kmh not in cache:
            run = replace(spec, speed_kmh=speed_kmh).tally()
            metrics = run.metrics()
            cache[speed_kmh] = metrics, tuple(validity_warnings(run, metrics))
        metrics = cache[speed_kmh][0]
        return _failure(metrics, accel_limit_g, absorbed_power_limit_w, require_contact), metrics

    def limit(speed_kmh: float, limited_by: str, acceptable: bool) -> SpeedLimit:
        _, metrics = evaluate(speed_kmh)
        return SpeedLimit(speed_kmh, limited_by, acceptable, metrics, cache[round(speed_kmh, 6)][1])

    failure, _ = evaluate(min_speed_kmh)
    if failure is not None:
        return limit(min_speed_kmh, failure, False)
    scan = np.arange(min_speed_kmh + SCAN_STEP_KMH, max_speed_kmh + 1e-9, SCAN_STEP_KMH).tolist()
    if not scan or scan[-1] < max_speed_kmh:
        scan.append(max_speed_kmh)
    good = min_speed_kmh
    for speed in scan:
        failure, _ = evaluate(speed)
        if failure is not None:
            bad, reason = speed, failure
            break
        good = speed
    else:
        return limit(max_speed_kmh, "none", True)
    steps = math.ceil(math.log2((bad - good) / resolution_kmh)) if bad - good > resolution_kmh else 0
    for _ in range(steps):
        middle = (good + bad) / 2
        failure, _ = evaluate(middle)
        if failure is None:
            good = middle
        else:
            bad, reason = middle, failure
    # Report on the resolution grid, rounding down so the reported speed itself was checked acceptable.
    return limit(good, reason, True)
