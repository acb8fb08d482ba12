"""Feed-forward torques: swing-leg gravity (paper 3.6) and stance ground reaction (3.7-3.8)."""

from __future__ import annotations

from math import cos, sin

from trotcli.robot import Leg

G = 9.81  # m/s^2


def leg_gravity(leg: Leg, q0: float, q1: float, q2: float, g: float = G):
    """Static gravity torque G(q) of one leg's links with the trunk upright, N·m.

    This is the torque the leg's motors must apply to hold it still in the air:
    G_j = sum_k m_k g d(z_k)/d(q_j), z_k the height of link k's centre of mass.
    """
    (hm, hc), (tm, tc), (cm, cc), (fm, fc), (sm, sc) = ((lk.mass, lk.com) for lk in leg.links)
    d, l1, l2 = leg.d, leg.l1, leg.l2
    s0, c0 = sin(q0), cos(q0)
    s1, c1 = sin(q1), cos(q1)
    b = q1 + q2
    sb, cb = sin(b), cos(b)
    # Each link's centre of mass in the frame rotated by q0 only: (uy, uz) and d(uz)/dq1,2.
    # R_y(a) c has z = -c_x sin a + c_z cos a; its derivative is -c_x cos a - c_z sin a.
    # the hip link and the shoulder fixed to it, as one body turning with q0
    hy, hz = hm * hc[1] + sm * sc[1], hm * hc[2] + sm * sc[2]
    uy_t = d + tc[1]
    uz_t = -tc[0] * s1 + tc[2] * c1
    duz_t1 = -tc[0] * c1 - tc[2] * s1
    # calf and foot hang from the knee at (0, d, -l1) rotated by q1, then rotate by q1 + q2
    kz, dkz1 = -l1 * c1, l1 * s1
    uy_c = d + cc[1]
    uz_c = kz + (-cc[0] * sb + cc[2] * cb)
    dcb = -cc[0] * cb - cc[2] * sb
    fz_ = fc[2] - l2
    uy_f = d + fc[1]
    uz_f = kz + (-fc[0] * sb + fz_ * cb)
    dfb = -fc[0] * cb - fz_ * sb
    sum_uy = hy + tm * uy_t + cm * uy_c + fm * uy_f
    sum_uz = hz + tm * uz_t + cm * uz_c + fm * uz_f
    t0 = g * (c0 * sum_uy - s0 * sum_uz)
    t1 = g * c0 * (tm * duz_t1 + cm * (dkz1 + dcb) + fm * (dkz1 + dfb))
    t2 = g * c0 * (cm * dcb + fm * dfb)
    return t0, t1, t2


def pair_forces(ri, rj, w):
    """Ground reaction forces (F_i, F_j) on two stance feet from static equilibrium.

    Solves the paper's eq. 6, A F = b with A = [[I, I], [[r_i]x, [r_j]x]], b = (w, 0), with
    the semantics of the pseudo-inverse F = A^+ b: A has rank 5 (no pair of forces makes a
    moment about the line between the feet), so b is first projected onto range(A), then the
    exact minimum-norm solution is taken. ``r`` are feet relative to the centre of mass and ``w``
    is the total support force (m g up), all in one frame. Plain floats, ~2 µs.
    """
    rix, riy, riz = ri
    rjx, rjy, rjz = rj
    wx, wy, wz = w
    dx, dy, dz = rix - rjx, riy - rjy, riz - rjz
    dd = dx * dx + dy * dy + dz * dz
    if dd < 1e-12:  # both feet at one point: split the load
        return (0.5 * wx, 0.5 * wy, 0.5 * wz), (0.5 * wx, 0.5 * wy, 0.5 * wz)
    # range(A) is orthogonal to n = (-(r_i x r_j), d): project b = (w, 0) off n.
    cx = riy * rjz - riz * rjy
    cy = riz * rjx - rix * rjz
    cz = rix * rjy - riy * rjx
    nn = cx * cx + cy * cy + cz * cz + dd
    k = -(cx * wx + cy * wy + cz * wz) / nn  # (n . b) / |n|^2, with n1 = -(ri x rj)
    fx, fy, fz = wx + k * cx, wy + k * cy, wz + k * cz  # force part: w - k n1
    mx, my, mz = -k * dx, -k * dy, -k * dz  # moment part: 0 - k d
    # Particular solution: F_j = f - F_i, d x F_i = m - r_j x f  =>  F_i = (m' x d) / |d|^2
    mpx = mx - (rjy * fz - rjz * fy)
    mpy = my - (rjz * fx - rjx * fz)
    mpz = mz - (rjx * fy - rjy * fx)
    ix = (mpy * dz - mpz * dy) / dd
    iy = (mpz * dx - mpx * dz) / dd
    iz = (mpx * dy - mpy * dx) / dd
    jx, jy, jz = fx - ix, fy - iy, fz - iz
    # Remove the null-space component along (d, -d) to get the minimum-norm solution.
    lam = ((ix - jx) * dx + (iy - jy) * dy + (iz - jz) * dz) / (2.0 * dd)
    return (
        (ix - lam * dx, iy - lam * dy, iz - lam * dz),
        (jx + lam * dx, jy + lam * dy, jz + lam * dz),
    )
