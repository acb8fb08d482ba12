"""The trot schedule: diagonal pairs swap between stance and swing every t_s (paper 3.10)."""

from __future__ import annotations

from trotcli.control.types import STANCE, SWING

# FR+RL enter stance first (while FL+RR swing), as the authors start their trot.
PAIRS = ((0, 3), (1, 2))
_FIRST_STANCE = (True, False, False, True)  # FR, FL, RR, RL


def step_index(t_trot: float, t_s: float) -> int:
    """Which step (0, 1, ...) trotting time t_trot (s) falls in."""
    # the small epsilon keeps t = k*t_s from landing in step k-1 through rounding
    return int((t_trot + 1e-9) // t_s)


def leg_phase(leg: int, step: int) -> int:
    """STANCE or SWING for a leg during a step."""
    in_stance = _FIRST_STANCE[leg] == (step % 2 == 0)
    return STANCE if in_stance else SWING
