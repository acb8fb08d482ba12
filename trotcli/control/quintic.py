"""Quintic polynomials with position, velocity and acceleration given at both ends."""

from __future__ import annotations


def quintic(p0: float, v0: float, a0: float, p1: float, v1: float, a1: float, T: float):
    """Coefficients (c0..c5) of p(t) = sum c_k t^k on [0, T] meeting the boundary values."""
    T2 = T * T
    T3 = T2 * T
    h = p1 - p0
    c3 = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T2) / (2.0 * T3)
    c4 = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T2) / (2.0 * T3 * T)
    c5 = (12.0 * h - 6.0 * (v1 + v0) * T - (a0 - a1) * T2) / (2.0 * T3 * T2)
    return (p0, v0, 0.5 * a0, c3, c4, c5)


def evaluate(c, t: float):
    """Position and velocity of quintic ``c`` at time t."""
    c0, c1, c2, c3, c4, c5 = c
    p = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    v = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)))
    return p, v


def acceleration(c, t: float) -> float:
    _, _, c2, c3, c4, c5 = c
    return 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5))


def smooth_step(s: float) -> float:
    """The rest-to-rest quintic 0 -> 1 on s in [0, 1] (zero velocity and acceleration at ends)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
