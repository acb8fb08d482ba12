"""The simulator's fall detector: trunk too low, or rolled or pitched beyond the limit."""

from math import cos, sin

import pytest

from trotcli.control.types import RobotState
from trotcli.runner import fall_reason


def state(z=0.3, roll=0.0, pitch=0.0, yaw=0.0):
    cr, sr = cos(roll / 2), sin(roll / 2)
    cp, sp = cos(pitch / 2), sin(pitch / 2)
    cy, sy = cos(yaw / 2), sin(yaw / 2)
    quat = (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
    z12 = [0.0] * 12
    return RobotState(0.0, z12, z12, z12, quat, (0, 0, 0), (0.0, 0.0, z), (0, 0, 0))


@pytest.mark.parametrize("yaw", [0.0, 2.0, -3.0])
def test_standing_at_any_heading_has_not_fallen(yaw):
    assert fall_reason(state(yaw=yaw, roll=0.79, pitch=-0.79), 0.15, 0.8) == ""


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"z": 0.149}, "below 0.15"),
        ({"roll": 0.81}, "roll +0.81"),
        ({"roll": -2.5}, "roll -2.50"),
        ({"pitch": 0.81}, "pitch +0.81"),
        ({"pitch": -1.2, "yaw": 1.0}, "pitch -1.20"),
    ],
)
def test_low_or_tilted_is_a_fall_and_says_which(kw, words):
    assert words in fall_reason(state(**kw), 0.15, 0.8)


def test_a_limit_beyond_a_right_angle_still_allows_any_pitch():
    assert fall_reason(state(pitch=1.4), 0.15, 2.0) == ""
    assert "roll" in fall_reason(state(roll=2.1), 0.15, 2.0)
