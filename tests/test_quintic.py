import random

import pytest

from trotcli.control.quintic import acceleration, evaluate, quintic, smooth_step


def test_quintic_meets_all_six_boundary_conditions():
    rng = random.Random(1)
    for _ in range(300):
        p0, v0, a0, p1, v1, a1 = (rng.uniform(-2, 2) for _ in range(6))
        T = rng.uniform(0.05, 3.0)
        c = quintic(p0, v0, a0, p1, v1, a1, T)
        assert evaluate(c, 0.0) == pytest.approx((p0, v0), abs=1e-9)
        assert acceleration(c, 0.0) == pytest.approx(a0, abs=1e-9)
        assert evaluate(c, T) == pytest.approx((p1, v1), abs=1e-7)
        assert acceleration(c, T) == pytest.approx(a1, abs=1e-6)


def test_quintic_velocity_is_the_derivative_of_position():
    c = quintic(0.1, -0.4, 0.0, 0.3, 0.2, 1.0, 0.2)
    h = 1e-7
    for t in (0.01, 0.05, 0.1, 0.19):
        dp = (evaluate(c, t + h)[0] - evaluate(c, t - h)[0]) / (2 * h)
        assert evaluate(c, t)[1] == pytest.approx(dp, rel=1e-6, abs=1e-8)


def test_constant_velocity_boundaries_give_a_straight_line():
    c = quintic(0.1, -0.5, 0.0, 0.0, -0.5, 0.0, 0.2)
    for t in (0.0, 0.05, 0.1, 0.2):
        assert evaluate(c, t) == pytest.approx((0.1 - 0.5 * t, -0.5), abs=1e-12)


def test_smooth_step():
    assert smooth_step(-1) == 0 and smooth_step(0) == 0
    assert smooth_step(0.5) == pytest.approx(0.5)
    assert smooth_step(1) == 1 and smooth_step(3) == 1
