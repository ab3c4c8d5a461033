"""The one error users see for bad input, and the checks that raise it.

Every message is one line naming the parameter, the value given and the valid
range (DEVELOPERS.md, "Errors"). The CLI prints it and exits with status 2; the
Python API raises it as a ``ValueError``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable


class ParameterError(ValueError):
    """A parameter value outside its valid range.

    Attributes:
        name: parameter name as the user spells it in the API (``speed_kmh``);
            the CLI turns it into its option (``--speed-kmh``).
        value: the rejected value.
        valid: the valid range or choices, in words.
    """

    def __init__(self, name: str, value: object, valid: str) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        super().__init__(self.message(name))

    def message(self, display_name: str) -> str:
        return f"{display_name} = {self.value!r} is invalid: valid range is {self.valid}"

    def __reduce__(self):  # a worker process's error reaches its parent whole
        return type(self), (self.name, self.value, self.valid)


def check_type(name: str, value: object, kind: type | tuple[type, ...], described: str) -> None:
    """Refuse a value that is not a ``kind`` (``described`` says what is expected: ``a SnowCover``)."""
    if not isinstance(value, kind):
        raise ParameterError(name, value, described)


def check_workers(workers: int) -> int:
    """Refuse a number of worker processes that is not a whole number >= 1."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "a whole number of processes, at least 1")
    return workers


def check_finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        # A numpy float32 or int64 is a number, but kept in a frozen parameter it would carry its own precision
        # into the physics: refused, saying how to pass it.
        hint = f" (a Python int or float: float({value!r}))" if isinstance(value, numbers.Real) else ""
        raise ParameterError(name, value, f"a finite number{hint}")
    if not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")
    return float(value)


def check_positive(name: str, value: float) -> float:
    value = check_finite(name, value)
    if value <= 0.0:
        raise ParameterError(name, value, "> 0")
    return value


def check_non_negative(name: str, value: float) -> float:
    value = check_finite(name, value)
    if value < 0.0:
        raise ParameterError(name, value, ">= 0")
    return value


def check_below(name: str, value: float, upper: float, upper_text: str) -> float:
    """Check 0 < value < upper; ``upper_text`` says where the bound comes from."""
    value = check_positive(name, value)
    if value >= upper:
        raise ParameterError(name, value, f"> 0 and < {upper_text}")
    return value


def check_choice(name: str, value: str, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if value not in choices:
        raise ParameterError(name, value, "one of " + ", ".join(choices))
    return value


class SimulationDiverged(RuntimeError):
    """A run left the physically possible states; raised instead of writing NaN."""

    def __init__(self, time_s: float, step: int, quantity: str, value: float) -> None:
        super().__init__(f"simulation diverged at t = {time_s:.6g} s (step {step}): {quantity} = {value!r}")
        self.time_s = time_s
        self.step = step
        self.quantity = quantity
        self.value = value

    def __reduce__(self):  # a worker process's error reaches its parent whole
        return type(self), (self.time_s, self.step, self.quantity, self.value)


SINKAGE_TOLERANCE_M = 1e-9
"""Round-off allowed on the sinkage bounds [0, z_w]."""
MAX_PLAUSIBLE_ACCEL_MPS2 = 1000 * 9.80665
"""No vehicle body or wheel accelerates at 1000 g: beyond it the integration has gone unstable."""


def check_physical(time_s, quantities: dict, max_sinkage_m: float, unilateral: bool, first_step: int = 0) -> None:
    """Stop a finished run that left the possible states; name the first bad time, step and quantity.

    ``quantities`` maps names to arrays whose first axis is the step: any
    non-finite value fails; names ending ``normal_force_n`` must be >= 0 for a
    unilateral tyre; names ending ``sinkage_m`` must lie in [0, z_w]; names ending
    ``accel_mps2`` must stay below ``MAX_PLAUSIBLE_ACCEL_MPS2`` in magnitude. ``first_step`` is the step of
    the first row (a block of a longer run).
    """
    import numpy as np

    for name, values in quantities.items():
        values = np.asarray(values)
        bad = ~np.isfinite(values)
        if name.endswith("normal_force_n") and unilateral:
            bad |= values < 0.0
        if name.endswith("accel_mps2"):
            bad |= np.abs(values) > MAX_PLAUSIBLE_ACCEL_MPS2
        if name.endswith("sinkage_m"):
            bad |= (values < -SINKAGE_TOLERANCE_M) | (values > max_sinkage_m + SINKAGE_TOLERANCE_M)
        if np.any(bad):
            flat = bad.reshape(bad.shape[0], -1).any(axis=1)
            step = int(np.argmax(flat))
            value = values.reshape(values.shape[0], -1)[step][bad.reshape(bad.shape[0], -1)[step]][0]
            raise SimulationDiverged(float(time_s[step]), first_step + step, name, float(value))
