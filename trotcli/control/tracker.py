"""The high-level tracker of paper section 4: feedback linearisation on the model of eqs. 7-9.

X = (x, y, θ) is the world pose of a tracked point P, offset c = (c_x, c_y) in the body frame
from C, the point midway between the rear hips. The model is Ẋ = B(θ) U with U = (vx, vy, ω)
and the control law (eq. 10) is U = B⁻¹ (Ẋ_ref + K (X_ref - X)), the yaw error wrapped.

Our controller takes U as the twist of the trunk origin (it turns about the trunk, not about
C), so B is built with the offset of P from the trunk origin, o = r_C + c. That is the same
eq. 9 with the origin of the body frame moved, and it is exact for a rigid body.
"""

from __future__ import annotations

from math import cos, sin

from trotcli.geometry import wrap


class Tracker:
    """Pure: pose and reference in, command U out."""

    def __init__(
        self,
        offset: tuple[float, float],
        K: tuple[float, float, float],
        limits: tuple[float, float, float],
    ):
        self.ox, self.oy = offset  # m, P from the trunk origin, body frame
        self.K = K  # 1/s, per axis (x, y, θ)
        self.limits = limits  # |vx|, |vy| (m/s), |ω| (rad/s)

    def point(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """Pose X of the tracked point from the trunk origin's position (m) and yaw (rad)."""
        c, s = cos(yaw), sin(yaw)
        return x + c * self.ox - s * self.oy, y + s * self.ox + c * self.oy, yaw

    def origin(self, X: tuple[float, float, float]) -> tuple[float, float, float]:
        """Inverse of `point`: the trunk origin's (x, y, yaw) that puts P at X."""
        x, y, th = X
        c, s = cos(th), sin(th)
        return x - (c * self.ox - s * self.oy), y - (s * self.ox + c * self.oy), th

    def b_matrix(self, th: float) -> tuple[tuple[float, float, float], ...]:
        """B(θ) of eq. 9 (rows), with the offset o of P from the trunk origin."""
        c, s = cos(th), sin(th)
        ox, oy = self.ox, self.oy
        return ((c, -s, -ox * s - oy * c), (s, c, ox * c - oy * s), (0.0, 0.0, 1.0))

    def b_inverse(self, th: float, xd: float, yd: float, thd: float):
        """U = B(θ)⁻¹ Ẋ: body twist of the trunk origin that moves P at (ẋ, ẏ, θ̇)."""
        c, s = cos(th), sin(th)
        # P's velocity = R v + ω × (R o): remove the rotation's part, then rotate into the body
        px = xd + thd * (s * self.ox + c * self.oy)
        py = yd - thd * (c * self.ox - s * self.oy)
        return c * px + s * py, -s * px + c * py, thd

    @staticmethod
    def error(X, ref) -> tuple[float, float, float]:
        """X_ref - X, the yaw wrapped to [-π, π)."""
        return ref[0] - X[0], ref[1] - X[1], wrap(ref[2] - X[2])

    def command(self, X, ref, ahead=None, T: float = 0.0):
        """(U, error) for pose X and reference ref = (x, y, θ, ẋ, ẏ, θ̇), eq. 10 saturated.

        With ``ahead`` (the reference T seconds later) the feed-forward is the reference's mean
        velocity over the coming T, B evaluated at the mid-interval heading: the command is held
        for a whole step, so this is eq. 10 for the sampled system. It removes the lag of one
        step that a held Ẋ_ref(t) has wherever the path bends (corners, yaw-rate changes).

        Saturation keeps the direction of the correction: the feedback part is scaled down
        (all axes by one factor) until U is within the limits; only if the feed-forward alone
        is out of bounds is it scaled as well.
        """
        e = self.error(X, ref)
        kx, ky, kt = self.K
        th = X[2]
        if ahead is not None and T > 0.0:
            xd, yd = (ahead[0] - ref[0]) / T, (ahead[1] - ref[1]) / T
            thd = wrap(ahead[2] - ref[2]) / T
            th = th + 0.5 * T * thd
        else:
            xd, yd, thd = ref[3], ref[4], ref[5]
        ff = self.b_inverse(th, xd, yd, thd)
        fb = self.b_inverse(th, kx * e[0], ky * e[1], kt * e[2])
        lim = self.limits
        beta = 1.0
        for f, m in zip(ff, lim, strict=True):
            if abs(f) > m:
                beta = min(beta, m / abs(f))
        ff = tuple(beta * f for f in ff)
        alpha = 1.0
        for f, g, m in zip(ff, fb, lim, strict=True):
            if g > 0.0 and f + g > m:
                alpha = min(alpha, max(0.0, (m - f) / g))
            elif g < 0.0 and f + g < -m:
                alpha = min(alpha, max(0.0, (-m - f) / g))
        u = tuple(f + alpha * g for f, g in zip(ff, fb, strict=True))
        return (u[0], u[1], u[2]), e
