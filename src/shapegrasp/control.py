"""Per-finger PID control of the contour error (section III-C).

Each finger has one PID on its contour error ``E = CT(theta) - Cd(theta)``
(pixels; positive means the object still sticks out, so the finger must
close). The output is the finger's closing speed (rad/s), integrated by the
loop into a position command. The controller has

* output limits (the fastest closing and opening speed),
* a rate limit (the largest change of speed per second),
* anti-windup: the integral is frozen while the output saturates in the
  direction of the error (conditional integration) and clamped to
  ``integral_limit``,
* a derivative term on the error, low-pass filtered (the desired contour is
  fixed during a run, so this is the derivative of the measured contour).
"""

from dataclasses import asdict, dataclass

import numpy as np

from .errors import InvalidInput

__all__ = ["PIDGains", "PID"]


@dataclass(frozen=True)
class PIDGains:
    """Gains and limits of a finger's PID.

    Attributes
    ----------
    kp : float
        Proportional gain ((rad/s) per px).
    ki : float
        Integral gain ((rad/s) per px s).
    kd : float
        Derivative gain ((rad/s) per px/s).
    output_limit : float
        Largest closing speed (rad/s); opening is limited to
        ``open_fraction * output_limit``.
    open_fraction : float
        Opening speed limit as a fraction of ``output_limit`` (0 to 1).
    rate_limit : float
        Largest change of speed (rad/s^2).
    integral_limit : float
        Clamp of the error integral (px s).
    derivative_filter : float
        Time constant of the derivative's low-pass filter (s).
    """

    kp: float = 0.0045
    ki: float = 0.0015
    kd: float = 0.0
    output_limit: float = 0.12
    open_fraction: float = 0.5
    rate_limit: float = 1.5
    integral_limit: float = 40.0
    derivative_filter: float = 0.1

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise InvalidInput(f"PID gain {name} must be a finite number >= 0, got {value!r}")
        if self.output_limit <= 0 or self.rate_limit <= 0:
            raise InvalidInput("PID output_limit and rate_limit must be positive")
        if self.open_fraction > 1:
            raise InvalidInput(f"PID open_fraction must be in [0, 1], got {self.open_fraction!r}")

    def to_dict(self):
        return asdict(self)


class PID:
    """One finger's controller. ``update(error, dt)`` returns a speed (rad/s)."""

    def __init__(self, gains=PIDGains()):
        self.gains = gains
        self.reset()

    def reset(self):
        self.integral = 0.0
        self.output = 0.0
        self._last_error = None
        self._derivative = 0.0

    def update(self, error, dt):
        g = self.gains
        if not dt > 0:
            raise InvalidInput(f"dt must be positive, got {dt!r}")
        error = float(error)
        if self._last_error is not None:
            raw = (error - self._last_error) / dt
            alpha = dt / (g.derivative_filter + dt)
            self._derivative += alpha * (raw - self._derivative)
        self._last_error = error
        lo, hi = -g.open_fraction * g.output_limit, g.output_limit
        unclamped = g.kp * error + g.ki * self.integral + g.kd * self._derivative
        saturated = (unclamped >= hi and error > 0) or (unclamped <= lo and error < 0)
        if not saturated:
            self.integral = float(np.clip(self.integral + error * dt, -g.integral_limit, g.integral_limit))
        target = float(np.clip(g.kp * error + g.ki * self.integral + g.kd * self._derivative, lo, hi))
        step = g.rate_limit * dt
        self.output = float(np.clip(target, self.output - step, self.output + step))
        return self.output
