"""Ride and shock measures a path planner needs (model-notes section 9).

- NRMM obstacle-crossing shock: peak vertical acceleration at the driver seat
  after a 4-pole, 30 Hz Butterworth low-pass (causal, as a data logger filters);
  the limit is 2.5 g.
- Absorbed power (Lee and Pradko): seat acceleration in ft/s^2 through the
  vertical absorbed-power filter H(s) = 14.5 s (s + 44) / ((s + 63)(s^2 + 24 s
  + 750)) (coefficients as in Project Chrono's ChAbsorbed_Power_Vertical), then
  the mean square of its output, in watts; 6 W is the NRMM ride limit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal

from snowcontact.params import STANDARD_GRAVITY_MPS2

SHOCK_FILTER_POLES = 4
SHOCK_FILTER_CUTOFF_HZ = 30.0
SHOCK_LIMIT_G = 2.5
ABSORBED_POWER_LIMIT_W = 6.0
FEET_PER_METRE = 1.0 / 0.3048
ABSORBED_POWER_NUMERATOR = (14.5, 14.5 * 44.0, 0.0)
ABSORBED_POWER_DENOMINATOR = tuple(np.polymul([1.0, 63.0], [1.0, 24.0, 750.0]))


def _sample_rate_hz(time_s: np.ndarray) -> float:
    return 1.0 / float(np.mean(np.diff(time_s)))


def shock_accel_mps2(time_s: np.ndarray, accel_mps2: np.ndarray) -> np.ndarray:
    """Seat acceleration after the NRMM 4-pole 30 Hz Butterworth low-pass, m/s^2."""
    sos = signal.butter(SHOCK_FILTER_POLES, SHOCK_FILTER_CUTOFF_HZ, fs=_sample_rate_hz(time_s), output="sos")
    return signal.sosfilt(sos, accel_mps2)


def peak_shock_mps2(time_s: np.ndarray, accel_mps2: np.ndarray) -> float:
    return float(np.max(np.abs(shock_accel_mps2(time_s, accel_mps2))))


def absorbed_power_w(time_s: np.ndarray, accel_mps2: np.ndarray) -> float:
    """Mean vertical absorbed power over the run, W."""
    b, a = signal.bilinear(ABSORBED_POWER_NUMERATOR, ABSORBED_POWER_DENOMINATOR, fs=_sample_rate_hz(time_s))
    weighted = signal.lfilter(b, a, accel_mps2 * FEET_PER_METRE)
    return float(np.mean(weighted**2))


@dataclass(frozen=True)
class CrossingMetrics:
    """What a planner needs of one obstacle crossing.

    Attributes:
        normal_force_variation_n: max - min of the (front) normal force, N.
        min_normal_force_n: smallest normal force of any wheel (0: lift-off), N.
        peak_body_accel_mps2: NRMM shock: peak |seat acceleration| after the
            30 Hz low-pass (body acceleration for the quarter-car), m/s^2.
        absorbed_power_w: mean absorbed power at the seat, W.
        max_sinkage_m: deepest rut under any wheel, m.
    """

    normal_force_variation_n: float
    min_normal_force_n: float
    peak_body_accel_mps2: float
    absorbed_power_w: float
    max_sinkage_m: float

    @property
    def peak_body_accel_g(self) -> float:
        return self.peak_body_accel_mps2 / STANDARD_GRAVITY_MPS2

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def crossing_metrics(result) -> CrossingMetrics:
    """Metrics of a quarter-car or half-car result (seat acceleration for the half-car)."""
    forces = [w["normal_force_n"] for w in result.wheels.values()]
    sinkages = [w["sinkage_m"] for w in result.wheels.values()]
    seat = result.seat_accel_mps2
    return CrossingMetrics(
        normal_force_variation_n=float(np.ptp(forces[0])),
        min_normal_force_n=float(min(np.min(f) for f in forces)),
        peak_body_accel_mps2=peak_shock_mps2(result.time_s, seat),
        absorbed_power_w=absorbed_power_w(result.time_s, seat),
        max_sinkage_m=float(max(np.max(s) for s in sinkages)),
    )
