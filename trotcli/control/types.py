"""The data that crosses the controller's boundary: robot state in, joint commands out.

Joint order everywhere is Unitree's: legs FR, FL, RR, RL; joint index 3*leg + (0 hip,
1 thigh, 2 calf).
"""

from __future__ import annotations

from dataclasses import dataclass, field

# Leg phase codes (one per leg in every JointCommand).
LIMP, STAND, STANCE, SWING, DAMP = 0, 1, 2, 3, 4
PHASE_NAMES = ("limp", "stand", "stance", "swing", "damp")


@dataclass(slots=True)
class RobotState:
    """What a backend measures, once per control tick.

    Positions and velocities are of the trunk origin (the URDF trunk frame), in the world.
    """

    t: float  # s, backend time
    q: list[float]  # rad, 12 joints
    dq: list[float]  # rad/s
    tau: list[float]  # N·m, measured (estimated) joint torque
    quat: tuple[float, float, float, float]  # trunk orientation w, x, y, z (world <- body)
    gyro: tuple[float, float, float]  # rad/s, body-frame angular velocity (IMU)
    pos: tuple[float, float, float]  # m, trunk origin in the world
    vel: tuple[float, float, float]  # m/s, trunk origin velocity in the world
    contact: tuple[bool, bool, bool, bool] = (False, False, False, False)
    omega_world: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s, world frame
    buttons: int = 0  # wireless-remote button bitfield (hardware; 0 in simulation)
    # m/s², body-frame specific force (the IMU's accelerometer: a - g, so +9.81 up at rest)
    acc: tuple[float, float, float] = (0.0, 0.0, 9.81)


@dataclass(slots=True)
class JointCommand:
    """What the A1's motor boards take, per joint. The receiver (the motor boards, or the
    simulator at every physics step) closes  tau = tau_ff + kp*(q_ref - q) + kd*(dq_ref - dq)."""

    q: list[float]  # rad, q_ref
    dq: list[float]  # rad/s, dq_ref
    kp: list[float]  # N·m/rad
    kd: list[float]  # N·m·s/rad
    tau: list[float]  # N·m, tau_ff
    phase: list[int] = field(default_factory=lambda: [LIMP] * 4)  # per leg, see PHASE_NAMES

    @staticmethod
    def zero() -> JointCommand:
        """Zero torque: no position, velocity or feed-forward term."""
        z = [0.0] * 12
        return JointCommand(list(z), list(z), list(z), list(z), list(z), [LIMP] * 4)
