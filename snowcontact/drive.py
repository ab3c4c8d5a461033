"""The driver: a PI controller on forward speed that sets each driven wheel's tractive force.

Its gains are stated in ``params`` (``SPEED_CONTROL_TIME_CONSTANT_S``,
``SPEED_CONTROL_INTEGRAL_TIME_S``): the proportional gain is the moving mass over
the time constant, the integral gain that over the integral time. The command
is shared evenly by the driven wheels and capped by the driveline's torque
limit; the ground caps it again by traction (``tire.traction_limit_n``). The
integral starts at the force that holds the speed at the start (no start-up
transient) and stops integrating while the command is capped (anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snowcontact.params import SPEED_CONTROL_INTEGRAL_TIME_S, SPEED_CONTROL_TIME_CONSTANT_S


@dataclass
class SpeedController:
    """PI speed control of a vehicle whose wheels all drive.

    Attributes:
        target_mps: speed to hold, m/s.
        proportional_n_per_mps: force per m/s of speed error, N s/m.
        integral_n_per_m: force per metre of integrated speed error, N/m.
        wheel_count: driven wheels.
        wheel_force_limit_n: largest tractive force per wheel the driveline gives, N.
        integral_m: the integrated speed error, m (the controller's state).
    """

    target_mps: float
    proportional_n_per_mps: float
    integral_n_per_m: float
    wheel_count: int
    wheel_force_limit_n: float
    integral_m: float = 0.0

    @classmethod
    def for_vehicle(
        cls, target_mps: float, moving_mass_kg: float, wheel_count: int, wheel_force_limit_n: float, holding_n: float
    ) -> SpeedController:
        """The controller of a vehicle of this mass, its integral set to give ``holding_n`` at zero error."""
        proportional = moving_mass_kg / SPEED_CONTROL_TIME_CONSTANT_S
        integral = proportional / SPEED_CONTROL_INTEGRAL_TIME_S
        return cls(target_mps, proportional, integral, wheel_count, wheel_force_limit_n, holding_n / integral)

    def command_n(self, speed_mps: float, dt_s: float, traction_capped: bool = False) -> np.ndarray:
        """Each wheel's tractive force command for the next step, N, shape (wheel_count,)."""
        per_wheel, self.integral_m = pi_step(
            self.target_mps,
            self.proportional_n_per_mps,
            self.integral_n_per_m,
            self.wheel_count,
            self.wheel_force_limit_n,
            self.integral_m,
            speed_mps,
            dt_s,
            traction_capped,
        )
        return np.full(self.wheel_count, per_wheel)


def pi_step(
    target_mps: float,
    proportional_n_per_mps: float,
    integral_n_per_m: float,
    wheel_count: int,
    wheel_force_limit_n: float,
    integral_m: float,
    speed_mps: float,
    dt_s: float,
    traction_capped: bool,
) -> tuple[float, float]:
    """One step of the controller: (each wheel's command, N; the new integral, m).

    Plain arithmetic on floats, which the snow contact plugin repeats in C (``pi_step`` in ``plugin/wong.c``,
    built without fused multiply-adds): both give the same commands bit for bit.
    """
    error = target_mps - speed_mps
    total = proportional_n_per_mps * error + integral_n_per_m * integral_m
    per_wheel = total / wheel_count
    capped = abs(per_wheel) >= wheel_force_limit_n or traction_capped
    if not capped or (error < 0.0) == (per_wheel > 0.0):  # integrate unless it winds further into the cap
        integral_m += error * dt_s
    return min(max(per_wheel, -wheel_force_limit_n), wheel_force_limit_n), integral_m
