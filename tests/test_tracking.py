"""The high-level tracker and path references (paper section 4, eqs. 7-12)."""

import math
import random

import numpy as np
import pytest

from trotcli.control.tracker import Tracker
from trotcli.geometry import wrap
from trotcli.mission import load_mission
from trotcli.mission.references import Circle, Lemniscate, Polyline, Reference, Yaw
from trotcli.runner import DONE
from trotcli.simulate import simulate
from trotcli.yamlfile import InputError


def _tracker(ox=-0.133, oy=0.02):
    return Tracker((ox, oy), (3.0, 3.0, 3.0), (1.0, 0.3, 1.0))


def test_b_times_b_inverse_is_identity():
    rng = random.Random(0)
    for _ in range(500):
        tr = _tracker(rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1))
        th = rng.uniform(-4, 4)
        v = [rng.uniform(-1, 1) for _ in range(3)]
        u = tr.b_inverse(th, *v)
        B = tr.b_matrix(th)
        back = [sum(B[r][c] * u[c] for c in range(3)) for r in range(3)]
        assert back == pytest.approx(v, abs=1e-12)


def test_b_moves_the_tracked_point_as_a_rigid_body():
    """Integrating the trunk twist U for a short time moves P by B(θ) U."""
    tr = _tracker()
    u = (0.4, -0.1, 0.7)
    th, dt = 0.3, 1e-6
    x0 = tr.point(0.0, 0.0, th)
    c, s = math.cos(th), math.sin(th)
    x1 = tr.point(dt * (c * u[0] - s * u[1]), dt * (s * u[0] + c * u[1]), th + dt * u[2])
    B = tr.b_matrix(th)
    pred = [sum(B[r][k] * u[k] for k in range(3)) for r in range(3)]
    assert [(a - b) / dt for a, b in zip(x1, x0, strict=True)] == pytest.approx(pred, abs=1e-5)


def test_yaw_error_is_wrapped_at_plus_minus_pi():
    tr = _tracker()
    e = tr.error((0.0, 0.0, math.pi - 0.01), (0.0, 0.0, -math.pi + 0.01))
    assert e[2] == pytest.approx(0.02)
    e = tr.error((0.0, 0.0, -math.pi + 0.01), (0.0, 0.0, math.pi - 0.01))
    assert e[2] == pytest.approx(-0.02)
    u, _ = tr.command((0.0, 0.0, math.pi - 0.01), (0, 0, -math.pi + 0.01, 0, 0, 0))
    assert 0 < u[2] < 0.1  # turns the short way


def test_saturation_keeps_the_direction_of_the_correction():
    tr = _tracker(0.0, 0.0)
    X = (0.0, 0.0, 0.0)
    ref = (2.0, 0.5, 0.0, 0.0, 0.0, 0.0)  # far: feedback (6, 1.5) is beyond every limit
    u, e = tr.command(X, ref)
    assert abs(u[0]) <= 1.0 + 1e-12 and abs(u[1]) <= 0.3 + 1e-12
    assert u[1] / u[0] == pytest.approx(0.5 / 2.0)  # not (1.0, 0.3)


def test_infeasible_feed_forward_is_scaled_not_clipped():
    tr = _tracker(0.0, 0.0)
    u, _ = tr.command((0, 0, 0), (0, 0, 0, 2.0, 0.6, 0.0))
    assert u[0] == pytest.approx(1.0) and u[1] == pytest.approx(0.3)


def _paths():
    return [
        Lemniscate(-2.0, 0.0, 2.0, 90.0),
        Lemniscate(1.0, 1.0, 1.5, 40.0, laps=1.5),
        Circle(0.0, 1.0, 1.0, 30.0, ccw=True),
        Circle(2.0, -1.0, 0.7, 25.0, ccw=False, phase=1.0),
        Polyline([(0, 0), (3, 0)], 0.4, 1.0),
        Polyline([(0, 0), (2, 0), (2, 2), (0, 2), (0, 0)], 0.3, 0.375),
        Polyline([(0, 0), (1, 1), (2, 0), (3, 0), (4, 1)], 0.25, 0.3),
    ]


@pytest.mark.parametrize("path", _paths(), ids=lambda p: type(p).__name__)
@pytest.mark.parametrize("yaw", ["tangent", "constant"])
@pytest.mark.parametrize("soft", [0.0, 3.0])
def test_reference_velocity_matches_finite_differences(path, yaw, soft):
    ref = Reference(path, Yaw(yaw, 1.2), soft)
    h = 1e-5
    for t in np.linspace(0.01, ref.duration - 0.01, 400):
        a, b, now = ref.at(t - h), ref.at(t + h), ref.at(t)
        fd = [(b[0] - a[0]) / (2 * h), (b[1] - a[1]) / (2 * h), wrap(b[2] - a[2]) / (2 * h)]
        assert now[3:] == pytest.approx(fd, abs=2e-4), t


def test_waypoint_headings_turn_smoothly_between_waypoints():
    path = Polyline([(0, 0), (2, 0), (2, 2)], 0.3, 0.4)
    yaw = Yaw("waypoints", headings=[0.0, 1.0, 3.0], distances=path.waypoint_s, speed=0.3)
    ref = Reference(path, yaw, 2.0)
    h = 1e-5
    assert ref.at(0.0)[2] == pytest.approx(0.0)
    assert ref.at(ref.duration)[2] == pytest.approx(3.0)
    for t in np.linspace(0.05, ref.duration - 0.05, 300):
        a, b = ref.at(t - h), ref.at(t + h)
        assert ref.at(t)[5] == pytest.approx(wrap(b[2] - a[2]) / (2 * h), abs=2e-4)


@pytest.mark.parametrize("path", _paths(), ids=lambda p: type(p).__name__)
def test_soft_start_leaves_the_path_unchanged(path):
    plain = Reference(path, Yaw("tangent"), 0.0)
    soft = Reference(path, Yaw("tangent"), 4.0)
    assert soft.at(0.0)[3:] == (0.0, 0.0, 0.0)  # starts at rest
    assert soft.at(soft.duration)[3:5] == pytest.approx((0.0, 0.0), abs=1e-12)  # ends at rest
    assert soft.at(soft.duration)[:2] == pytest.approx(plain.at(plain.duration)[:2], abs=1e-9)
    sigmas = [soft.warp(t)[0] for t in np.linspace(0, soft.duration, 2000)]
    assert all(b >= a for a, b in zip(sigmas, sigmas[1:], strict=False))  # never goes back
    for t in np.linspace(0, soft.duration, 300):
        s, _ = soft.warp(t)
        assert soft.at(t)[:3] == pytest.approx(plain.at(s)[:3], abs=1e-9)


def test_square_corners_are_rounded_and_the_path_closes():
    p = Polyline([(0, 0), (2, 0), (2, 2), (0, 2), (0, 0)], 0.3, 0.375)
    # three corners (the last waypoint is the end, not a corner)
    assert p.length == pytest.approx(8 - 3 * (2 * 0.375) + 3 * (math.pi / 2 * 0.375))
    x, y, _, _ = p.point(p.duration)
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-12)
    heading_rate = max(abs(p.curvature_heading(s)[1]) for s in np.linspace(0, p.duration, 999))
    assert heading_rate == pytest.approx(0.3 / 0.375)  # finite curvature


def _write(tmp_path, text):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return p


def test_infeasible_reference_names_the_place(tmp_path):
    p = _write(tmp_path, "kind: curve\ncurve: {type: circle, radius: 0.5, period: 2}\n")
    with pytest.raises(InputError) as exc:
        load_mission(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}:2: curve: infeasible")
    assert " at t = " in msg and "arc length" in msg and "over the a1 limit" in msg


def test_too_tight_corner_and_too_short_legs_are_refused(tmp_path):
    p = _write(
        tmp_path,
        "kind: waypoints\nwaypoints: [[0, 0], [2, 0], [2, 2]]\nspeed: 0.3\ncorner_radius: 0.1\n",
    )
    with pytest.raises(InputError, match=r":4: corner_radius: 0.1 m is too tight"):
        load_mission(p)
    p = _write(
        tmp_path,
        "kind: waypoints\nwaypoints:\n  - [0, 0]\n  - [0.2, 0]\n  - [0.2, 2]\nspeed: 0.3\n",
    )
    with pytest.raises(InputError, match=r":4: waypoints\[1\]: the corner needs"):
        load_mission(p)


def test_tracker_rate_above_the_step_rate_is_refused(tmp_path):
    p = _write(
        tmp_path,
        "kind: curve\ncurve: {type: line, start: [0, 0], end: [1, 0], "
        "speed: 0.2}\ntracker:\n  rate: 50\n",
    )
    with pytest.raises(InputError, match=r":4: tracker.rate: 50 Hz is faster than one update"):
        load_mission(p)


def test_short_lemniscate_is_tracked_within_half_the_paper_band(tmp_path):
    p = _write(
        tmp_path,
        "kind: curve\ncurve: {type: lemniscate, center: [-1, 0], size: 1, "
        "period: 25}\nyaw: tangent\ntracker: {K: 3, c: [0.05, 0]}\n",
    )
    m = load_mission(p)
    res = simulate(m)
    assert res.status == DONE, res.reason
    tr = res.trace
    assert tr.t[-1] >= 25.0
    e = tr.X_ref - tr.X
    e[:, 2] = (e[:, 2] + np.pi) % (2 * np.pi) - np.pi
    worst = np.abs(e).max(axis=0)
    assert worst[0] <= 0.025 and worst[1] <= 0.025 and worst[2] <= 0.025, worst
    # and it really went around: the tracked point covered the figure eight
    assert np.ptp(tr.X[:, 0]) > 1.5 and np.ptp(tr.X[:, 1]) > 0.5
