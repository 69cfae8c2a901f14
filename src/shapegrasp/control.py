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

from .checks import NON_NEGATIVE, POSITIVE, Range, check_fields
from .errors import InvalidInput

__all__ = ["PIDGains", "PID", "JacobianGains", "JacobianController"]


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
        allowed = {name: NON_NEGATIVE for name in self.__dataclass_fields__}
        allowed.update(output_limit=POSITIVE, rate_limit=POSITIVE, open_fraction=Range(0.0, 1.0))
        check_fields(self, allowed, prefix="PID gain ")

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


@dataclass(frozen=True)
class JacobianGains:
    """Settings of the model-based controller (:class:`JacobianController`).

    Attributes
    ----------
    gain : float
        Fraction of the Gauss-Newton step taken per second (1/s).
    damping : float
        Levenberg-Marquardt damping of the step (px/rad).
    output_limit, open_fraction : float
        Closing and opening speed limits, as for the PID (rad/s).
    min_step : float
        How far the commands must have moved since the last update before
        the Jacobian is updated again (rad; about 3 px of fingertip travel).
        On the fake benchmark (``reach``, seed 0's 100 tasks) 0.005-0.02
        halved 51-53; updating every frame (the old 1e-4) halved 28.
    """

    gain: float = 1.5
    damping: float = 20.0
    output_limit: float = 0.12
    open_fraction: float = 0.5
    min_step: float = 0.01

    def __post_init__(self):
        allowed = {name: POSITIVE for name in self.__dataclass_fields__}
        allowed["open_fraction"] = Range(0.0, 1.0, low_open=True)
        check_fields(self, allowed, prefix="Jacobian setting ")

    def to_dict(self):
        return asdict(self)


class JacobianController:
    """Shape servoing with an online-estimated deformation Jacobian.

    The error vector ``y`` (the fingers' errors and the global contour error
    sampled around the object, px) is modelled as linear in the finger
    commands ``q`` (rad): ``dy = J dq``. ``J`` starts from a model (each
    finger moves the contour where it touches) and is corrected by Broyden's
    rank-one update ``J += (dy - J dq) dq^T / (dq^T dq)``, as in visual
    servoing of deformable objects, each time the commands have moved by
    more than ``min_step`` since the last update (``dq`` and ``dy`` are
    taken over that whole move: over a single frame the fingers move a
    fraction of a pixel, the error's pixel noise is most of ``dy``, and the
    updates shrank ``J`` until its damped steps stopped the fingers). The
    command moves along the damped Gauss-Newton step ``-(J^T J + damping^2 I)^-1 J^T y``, a fraction
    ``gain`` of it per second, within the speed limits.

    Parameters
    ----------
    jacobian : (M, F) float array
        Initial ``dy/dq`` (px/rad).
    gains : JacobianGains
    """

    def __init__(self, jacobian, gains=JacobianGains()):
        self.gains = gains
        self.jacobian = np.array(jacobian, float)
        self._last = None
        self.updates = 0

    def reset(self):
        self._last = None

    def speeds(self, y, q, dt):
        """Finger speeds (rad/s) for error `y` at commands `q`."""
        g = self.gains
        y = np.asarray(y, float)
        q = np.asarray(q, float)
        if self._last is None:
            self._last = (y, q)
        else:
            dq = q - self._last[1]
            if float(dq @ dq) > g.min_step**2:
                dy = y - self._last[0]
                j = self.jacobian
                self.jacobian = j + np.outer(dy - j @ dq, dq) / float(dq @ dq)
                self.updates += 1
                self._last = (y, q)
        j = self.jacobian
        step = -np.linalg.solve(j.T @ j + g.damping**2 * np.eye(j.shape[1]), j.T @ y)
        return np.clip(g.gain * step, -g.open_fraction * g.output_limit, g.output_limit)
