"""Leg kinematics: IK∘FK identity, FK against PyBullet, Jacobian against finite differences."""

import random
from math import cos, pi, sin

import pytest

from trotcli.control.kinematics import fk, fk_jacobian, ik, ik_velocity, jt_mul, solve3
from trotcli.robot import JOINT_NAMES, LEG_NAMES

N = 600


def _random_poses(leg, rng, n=N):
    """Random joint angles with the foot below the thigh joint (the IK's branch)."""
    out = []
    while len(out) < n:
        q = (rng.uniform(-0.8, 0.8), rng.uniform(-1.0, 2.2), rng.uniform(-2.69, -0.92))
        b = q[1] + q[2]
        pz = -leg.l1 * cos(q[1]) - leg.l2 * cos(b)
        if pz < -0.02:
            out.append(q)
    return out


def test_standing_pose_matches_the_known_angles(robot):
    leg = robot.legs[0]
    q = ik(0.0, leg.d, -0.3, leg.d, leg.l1, leg.l2)
    assert q == pytest.approx((0.0, 0.7227, -1.4455), abs=1e-4)


@pytest.mark.parametrize("i", range(4))
def test_ik_inverts_fk(robot, i):
    leg = robot.legs[i]
    rng = random.Random(i)
    for q in _random_poses(leg, rng):
        p = fk(*q, leg.d, leg.l1, leg.l2)
        q2 = ik(*p, leg.d, leg.l1, leg.l2)
        assert q2 == pytest.approx(q, abs=1e-9)
        assert fk(*q2, leg.d, leg.l1, leg.l2) == pytest.approx(p, abs=1e-9)


def test_ik_projects_unreachable_targets_instead_of_failing(robot):
    leg = robot.legs[1]
    q = ik(0.0, leg.d, -1.0, leg.d, leg.l1, leg.l2)  # 1 m below the hip: too far
    p = fk(*q, leg.d, leg.l1, leg.l2)
    assert q[2] == pytest.approx(0.0, abs=1e-6)  # leg stretched
    assert p[2] == pytest.approx(-(leg.l1 + leg.l2), abs=1e-6)


def test_fk_matches_pybullet(robot, urdf_path):
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        base = (0.0, 0.0, 1.0)  # loadURDF places the trunk origin (link frame) here
        body = pb.loadURDF(str(urdf_path), base, useFixedBase=True, physicsClientId=cid)
        idx = {}
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            idx[info[1].decode()] = j
            idx[info[12].decode()] = j
        urdf = {"hip": "hip_joint", "thigh": "upper_joint", "calf": "lower_joint"}
        origin = base
        rng = random.Random(7)
        worst = 0.0
        for leg, name in zip(robot.legs, LEG_NAMES, strict=True):
            joints = [idx[f"{name}_{urdf[jn]}"] for jn in JOINT_NAMES]
            toe = idx[f"{name}_toe"]
            for q in _random_poses(leg, rng, 150):
                for j, a in zip(joints, q, strict=True):
                    pb.resetJointState(body, j, a, physicsClientId=cid)
                ls = pb.getLinkState(body, toe, computeForwardKinematics=True, physicsClientId=cid)
                got = [ls[4][a] - origin[a] for a in range(3)]
                p = fk(*q, leg.d, leg.l1, leg.l2)
                want = [leg.hip[a] + p[a] for a in range(3)]
                worst = max(worst, *(abs(g - w) for g, w in zip(got, want, strict=True)))
        assert worst <= 1e-6
    finally:
        pb.disconnect(cid)


@pytest.mark.parametrize("i", range(4))
def test_jacobian_matches_finite_differences(robot, i):
    leg = robot.legs[i]
    rng = random.Random(10 + i)
    h = 1e-6
    for q in _random_poses(leg, rng, 200):
        _, j = fk_jacobian(*q, leg.d, leg.l1, leg.l2)
        for col in range(3):
            qp, qm = list(q), list(q)
            qp[col] += h
            qm[col] -= h
            pp = fk(*qp, leg.d, leg.l1, leg.l2)
            pm = fk(*qm, leg.d, leg.l1, leg.l2)
            for row in range(3):
                assert j[3 * row + col] == pytest.approx((pp[row] - pm[row]) / (2 * h), abs=1e-7)


def test_solve3_and_transpose_product():
    rng = random.Random(3)
    for _ in range(200):
        j = [rng.uniform(-1, 1) for _ in range(9)]
        x = [rng.uniform(-1, 1) for _ in range(3)]
        v = [sum(j[3 * r + c] * x[c] for c in range(3)) for r in range(3)]
        det = (
            j[0] * (j[4] * j[8] - j[5] * j[7])
            - j[1] * (j[3] * j[8] - j[5] * j[6])
            + j[2] * (j[3] * j[7] - j[4] * j[6])
        )
        if abs(det) > 1e-3:
            assert solve3(j, v) == pytest.approx(x, abs=1e-8)
        jt = jt_mul(j, x)
        assert jt == pytest.approx([sum(j[3 * r + c] * x[r] for r in range(3)) for c in range(3)])


def test_fk_is_periodic_in_the_hip_angle(robot):
    leg = robot.legs[2]
    a = fk(0.3, 0.5, -1.2, leg.d, leg.l1, leg.l2)
    b = fk(0.3 + 2 * pi, 0.5, -1.2, leg.d, leg.l1, leg.l2)
    assert a == pytest.approx(b)
    assert sin(0) == 0


@pytest.mark.parametrize("i", range(4))
def test_ik_velocity_equals_ik_and_the_jacobian_solve(robot, i):
    """The closed-form joint rates agree with solving J q̇ = v, and map back to v."""
    leg = robot.legs[i]
    rng = random.Random(10 + i)
    for q in _random_poses(leg, rng, 300):
        p = fk(*q, leg.d, leg.l1, leg.l2)
        v = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2))
        out = ik_velocity(*p, *v, leg.d, leg.l1, leg.l2)
        q_ik = ik(*p, leg.d, leg.l1, leg.l2)
        _, j = fk_jacobian(*q_ik, leg.d, leg.l1, leg.l2)
        assert out[:3] == q_ik
        assert out[3:] == pytest.approx(solve3(j, v), rel=1e-9, abs=1e-9)
        back = jt_mul((j[0], j[3], j[6], j[1], j[4], j[7], j[2], j[5], j[8]), out[3:])
        assert back == pytest.approx(v, abs=1e-9)  # J q̇ = v (J^T of the transpose is J)


def test_ik_velocity_is_zero_at_a_singular_pose(robot):
    leg = robot.legs[0]
    x, y, z = fk(0.0, 0.0, 0.0, leg.d, leg.l1, leg.l2)  # leg straight: the knee is singular
    assert ik_velocity(x, y, z, 0.3, 0.1, 0.2, leg.d, leg.l1, leg.l2)[3:] == (0.0, 0.0, 0.0)
