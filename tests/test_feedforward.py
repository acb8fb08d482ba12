"""Feed-forward torques against independent references (numpy's pinv, PyBullet's dynamics)."""

import random

import numpy as np
import pytest

from trotcli.control.feedforward import G, leg_gravity, pair_forces
from trotcli.robot import JOINT_NAMES, LEG_NAMES


def _skew(r):
    x, y, z = r
    return np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def _pinv_forces(ri, rj, w, m=(0.0, 0.0, 0.0)):
    a = np.block([[np.eye(3), np.eye(3)], [_skew(ri), _skew(rj)]])
    b = np.concatenate([w, m])
    f = np.linalg.pinv(a) @ b
    return f[:3], f[3:]


def test_pair_forces_equal_the_pseudo_inverse_solution():
    rng = np.random.default_rng(0)
    mg = 12.458 * G
    for _ in range(2000):
        # diagonal feet around the centre of mass, about 0.3 m below it, arbitrary tilt
        ri = np.array([0.18, -0.13, -0.3]) + rng.uniform(-0.1, 0.1, 3)
        rj = np.array([-0.18, 0.13, -0.3]) + rng.uniform(-0.1, 0.1, 3)
        up = rng.normal(size=3) * 0.3 + np.array([0, 0, 1.0])
        w = mg * up / np.linalg.norm(up)
        fi, fj = pair_forces(tuple(ri), tuple(rj), tuple(w))
        ei, ej = _pinv_forces(ri, rj, w)
        assert np.allclose(fi, ei, atol=1e-8) and np.allclose(fj, ej, atol=1e-8)


def test_pair_forces_with_a_moment_equal_the_pseudo_inverse_solution():
    """b = (w, m): the yaw damping's moment and the velocity feedback's horizontal force."""
    rng = np.random.default_rng(2)
    for _ in range(2000):
        ri = np.array([0.18, -0.13, -0.3]) + rng.uniform(-0.1, 0.1, 3)
        rj = np.array([-0.18, 0.13, -0.3]) + rng.uniform(-0.1, 0.1, 3)
        w = np.array([0.0, 0.0, 122.0]) + rng.uniform(-40.0, 40.0, 3)
        m = rng.uniform(-20.0, 20.0, 3)
        fi, fj = pair_forces(tuple(ri), tuple(rj), tuple(w), tuple(m))
        ei, ej = _pinv_forces(ri, rj, w, m)
        assert np.allclose(fi, ei, atol=1e-8) and np.allclose(fj, ej, atol=1e-8)


def test_a_yaw_moment_is_made_exactly_and_leaves_the_support_force():
    """A moment about the vertical is in range(A) for feet apart: the pair makes all of it with
    opposite horizontal forces, and the total force is still w."""
    ri, rj = (0.18, -0.13, -0.3), (-0.18, 0.13, -0.3)
    fi, fj = pair_forces(ri, rj, (0.0, 0.0, 122.0), (0.0, 0.0, 10.0))
    f = np.add(fi, fj)
    moment = np.cross(ri, fi) + np.cross(rj, fj)
    assert np.allclose(f, (0.0, 0.0, 122.0), atol=1e-9)
    assert np.allclose(moment, (0.0, 0.0, 10.0), atol=1e-9)
    assert fi[0] * fj[0] < 0.0 and fi[1] * fj[1] < 0.0  # a couple, not a push


def test_pair_forces_carry_the_weight_when_the_com_is_between_the_feet():
    fi, fj = pair_forces((0.2, -0.1, -0.3), (-0.2, 0.1, -0.3), (0.0, 0.0, 100.0))
    assert fi[2] + fj[2] == pytest.approx(100.0)
    assert fi[2] == pytest.approx(50.0) and fj[2] == pytest.approx(50.0)


def test_pair_forces_are_frame_independent():
    """Solving in the body frame (as the controller does) equals solving in the world frame."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        ang = rng.uniform(-0.4, 0.4, 3)
        cx, cy, cz = np.cos(ang)
        sx, sy, sz = np.sin(ang)
        rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        R = rz @ ry @ rx
        ri_b = np.array([0.18, -0.13, -0.3]) + rng.uniform(-0.05, 0.05, 3)
        rj_b = np.array([-0.18, 0.13, -0.3]) + rng.uniform(-0.05, 0.05, 3)
        w_w = np.array([0, 0, 122.0])
        fi_w, fj_w = _pinv_forces(R @ ri_b, R @ rj_b, w_w)
        fi_b, fj_b = pair_forces(tuple(ri_b), tuple(rj_b), tuple(R.T @ w_w))
        assert np.allclose(R @ np.array(fi_b), fi_w, atol=1e-8)
        assert np.allclose(R @ np.array(fj_b), fj_w, atol=1e-8)


def test_swing_gravity_torque_matches_pybullet_inverse_dynamics_at_rest(robot, urdf_path):
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -G, physicsClientId=cid)
        body = pb.loadURDF(str(urdf_path), [0, 0, 1], useFixedBase=True, physicsClientId=cid)
        movable, names = [], []
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            if info[2] == pb.JOINT_REVOLUTE:
                movable.append(j)
                names.append(info[1].decode())
        urdf = {"hip": "hip_joint", "thigh": "upper_joint", "calf": "lower_joint"}
        order = [names.index(f"{leg}_{urdf[jn]}") for leg in LEG_NAMES for jn in JOINT_NAMES]
        rng = random.Random(5)
        for _ in range(100):
            q = [
                rng.uniform(-0.8, 0.8)
                if k % 3 == 0
                else (rng.uniform(-1.0, 2.5) if k % 3 == 1 else rng.uniform(-2.69, -0.92))
                for k in range(12)
            ]
            q_pb = [0.0] * len(movable)
            for k, pos in enumerate(order):
                q_pb[pos] = q[k]
            zero = [0.0] * len(movable)
            tau = pb.calculateInverseDynamics(body, q_pb, zero, zero, physicsClientId=cid)
            for i, leg in enumerate(robot.legs):
                mine = leg_gravity(leg, *q[3 * i : 3 * i + 3])
                theirs = [tau[order[3 * i + a]] for a in range(3)]
                assert mine == pytest.approx(theirs, abs=1e-6)
    finally:
        pb.disconnect(cid)
