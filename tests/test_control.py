import numpy as np
import pytest

from shapegrasp.control import PID, PIDGains
from shapegrasp.errors import InvalidInput

DT = 1 / 30


def test_proportional_response_within_limits():
    pid = PID(PIDGains(kp=0.01, ki=0.0, kd=0.0, rate_limit=100.0))
    assert pid.update(5.0, DT) == pytest.approx(0.05)
    assert pid.update(-2.0, DT) == pytest.approx(-0.02)


def test_output_limits_close_and_open():
    g = PIDGains(kp=1.0, ki=0.0, output_limit=0.12, open_fraction=0.5, rate_limit=100.0)
    pid = PID(g)
    assert pid.update(100.0, DT) == pytest.approx(0.12)
    assert pid.update(-100.0, DT) == pytest.approx(-0.06)


def test_rate_limit():
    pid = PID(PIDGains(kp=1.0, ki=0.0, output_limit=1.0, rate_limit=1.5))
    outputs = [pid.update(100.0, DT) for _ in range(5)]
    np.testing.assert_allclose(np.diff([0.0] + outputs), 1.5 * DT)


def test_anti_windup_freezes_the_integral_while_saturated():
    g = PIDGains(kp=0.001, ki=0.01, output_limit=0.05, rate_limit=100.0, integral_limit=1000.0)
    pid = PID(g)
    for _ in range(300):  # 10 s of a large error: saturated almost at once
        pid.update(50.0, DT)
    assert pid.integral < 6.0  # without anti-windup it would be 500 px s
    # when the error reverses, the output leaves saturation within a few frames
    n = next(i for i in range(100) if pid.update(-5.0, DT) < 0.05 - 1e-9)
    assert n <= 3


def test_integral_removes_a_steady_error():
    pid = PID(PIDGains(kp=0.0, ki=0.01, rate_limit=100.0))
    out = [pid.update(2.0, DT) for _ in range(30)]
    assert out[-1] == pytest.approx(0.01 * 2.0 * 1.0, rel=0.05)  # 1 s of 2 px


def test_derivative_is_on_the_error_and_filtered():
    pid = PID(PIDGains(kp=0.0, ki=0.0, kd=0.01, derivative_filter=0.1, rate_limit=100.0))
    pid.update(0.0, DT)
    first = pid.update(3.0, DT)  # a step: filtered, so a fraction of kd * 90 px/s
    assert 0 < first < 0.01 * 3.0 / DT


@pytest.mark.parametrize("kwargs", [{"kp": -1.0}, {"output_limit": 0.0}, {"open_fraction": 2.0},
                                    {"ki": float("nan")}])
def test_bad_gains(kwargs):
    with pytest.raises(InvalidInput):
        PIDGains(**kwargs)


def test_bad_dt():
    with pytest.raises(InvalidInput, match="dt"):
        PID().update(1.0, 0.0)


def _servo(gains, steps=300, noise_px=0.7, seed=0):
    """Run the Jacobian controller on a noisy linear plant ``y = y0 + J q`` whose fingers lag the commands
    (first order, 0.1 s) as a position-controlled hand's do; the final ``|y|`` of the finger rows."""
    from shapegrasp.control import JacobianController

    rng = np.random.default_rng(seed)
    true = -np.array([[350.0, 40.0, 0.0], [30.0, 420.0, 20.0], [0.0, 50.0, 300.0]])
    y0 = np.array([7.0, 6.0, 9.0])
    jc = JacobianController(-300.0 * np.eye(3), gains)  # the model's guess, not the plant's own
    command = q = np.zeros(3)
    for _ in range(steps):
        y = y0 + true @ q + rng.normal(0.0, noise_px, 3)
        command = command + jc.speeds(y, q, DT) * DT
        q = q + (command - q) * DT / 0.1
    return np.abs(y0 + true @ q)


def test_jacobian_servo_reaches_the_target_under_pixel_noise():
    from shapegrasp.control import JacobianGains

    # its updates wait for the fingers to move min_step: over one frame pixel noise would be most of dy
    assert _servo(JacobianGains()).max() < 1.0
    # updating on every frame's sub-pixel move (the old min_step) shrinks J until its damped steps stop the fingers
    assert _servo(JacobianGains(min_step=1e-4)).max() > 2.0
