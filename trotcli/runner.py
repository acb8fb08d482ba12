"""The one loop: mission -> command U -> controller -> joint command -> backend, once per tick.

Everything else (the logger, the progress bar, the trace for the summary) watches from the
side. The loop is paced by the backend: the simulator steps physics, the robot's backend waits
for the next 2 ms slot.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from math import cos, sin

import numpy as np

from trotcli.control.controller import Controller
from trotcli.control.types import JointCommand, RobotState
from trotcli.geometry import rpy, yaw_of
from trotcli.mission import Mission
from trotcli.mission.feasibility import make_tracker

DONE, FELL, ABORTED = "done", "fell", "aborted"


class StopFlag:
    """Set from a signal handler; the loop ends cleanly at the next tick."""

    def __init__(self) -> None:
        self.reason = ""

    def set(self, reason: str) -> None:
        if not self.reason:
            self.reason = reason

    def __bool__(self) -> bool:
        return bool(self.reason)


@dataclass
class Trace:
    """Per-tick samples of the trotting part of a run, for the summary (numpy arrays)."""

    t: np.ndarray  # s, mission time
    u: np.ndarray  # (n, 3) command actually used (saturated)
    v_body: np.ndarray  # (n, 3) measured vx, vy (heading frame, m/s) and yaw rate (rad/s)
    pose: np.ndarray  # (n, 3) trunk origin x, y (m) and yaw (rad)
    X: np.ndarray  # (n, 3) tracked point x, y, θ (path missions; NaN otherwise)
    X_ref: np.ndarray  # (n, 3) its reference at the same time


@dataclass
class RunResult:
    status: str  # done, fell, aborted
    reason: str
    t_mission: float  # s of mission time reached
    t_robot: float  # s of robot time simulated or run, start-up included
    wall: float  # s
    trace: Trace
    events: list = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return 0 if self.status == DONE else 1


class VelocityCommander:
    """U(t) straight from a velocity script."""

    def __init__(self, mission: Mission):
        self.script = mission.script

    lead_in = 0.0

    def spawn_pose(self):
        return None

    def begin(self, state: RobotState) -> None:
        pass

    def command(self, t: float, state: RobotState):
        return self.script.command(t)

    def track(self, t: float, state: RobotState):
        return _NAN3, _NAN3


_NAN3 = (float("nan"),) * 3


class TrackerCommander:
    """U from the high-level tracker, updated every `period` (one step by default), held between.

    The update lands on the tick where the controller plans the next step, so each step is
    planned with a command computed from the pose at that instant.
    """

    def __init__(self, mission: Mission):
        self.mission = mission
        self.ref = mission.reference
        self.tracker = make_tracker(mission)
        self.period = mission.tracker.period
        self.lead_in = mission.tracker.lead_in
        self.preview = mission.tracker.preview
        self.next = -self.lead_in
        self.u = (0.0, 0.0, 0.0)
        self.steps: list[tuple] = []  # (t, U, X, X_ref, error) at every update

    def spawn_pose(self):
        """World frame: start the robot with its tracked point on the reference's first pose."""
        if self.mission.frame != "world":
            return None
        x, y, th, *_ = self.ref.at(0.0)
        return self.tracker.origin((x, y, th))

    def begin(self, state: RobotState) -> None:
        if self.mission.frame == "start":
            self.ref.anchor(self._X(state))

    def _X(self, state: RobotState):
        return self.tracker.point(state.pos[0], state.pos[1], yaw_of(state.quat))

    def command(self, t: float, state: RobotState):
        if t >= self.next - 1e-9:
            X = self._X(state)
            ref = self.ref.at(t)  # before t = 0 (the lead-in): hold the first pose
            ahead = self.ref.at(t + self.period) if self.preview else None
            self.u, e = self.tracker.command(X, ref, ahead, self.period)
            self.steps.append((t, self.u, X, ref[:3], e))
            self.next += self.period
        return self.u

    def track(self, t: float, state: RobotState):
        return self._X(state), self.ref.at(t)[:3]


def make_commander(mission: Mission):
    return VelocityCommander(mission) if mission.script is not None else TrackerCommander(mission)


def body_velocity(state: RobotState, yaw: float) -> tuple[float, float, float]:
    """Trunk velocity in the heading frame (vx forward, vy left, m/s) and yaw rate (rad/s)."""
    c, s = cos(yaw), sin(yaw)
    vx, vy = state.vel[0], state.vel[1]
    return c * vx + s * vy, -s * vx + c * vy, state.omega_world[2]


def fall_reason(state: RobotState, min_height: float, max_tilt: float) -> str:
    roll, pitch, _ = rpy(state.quat)
    if state.pos[2] < min_height:
        return f"trunk at {state.pos[2]:.3f} m, below {min_height:g} m"
    if abs(roll) > max_tilt or abs(pitch) > max_tilt:
        return f"trunk tilted (roll {roll:+.2f}, pitch {pitch:+.2f} rad; limit {max_tilt:g})"
    return ""


def run(
    mission: Mission,
    backend,
    *,
    commander=None,
    progress=None,
    stop: StopFlag | None = None,
    log=None,
) -> RunResult:
    """Run a mission to its end, a fall, or a stop request. Never raises for a fall."""
    robot = mission.robot
    ctrl = Controller(robot)
    commander = commander or make_commander(mission)
    dt = robot.controller.dt
    # mission time 0: after the start-up and the commander's lead-in (trotting in place while
    # the first steps' transient settles, holding the reference's first pose)
    t_trot0 = ctrl.t_trot0 + commander.lead_in
    n_ticks = int(round((t_trot0 + mission.duration) / dt))
    ts, us, vs, poses, xs, refs = [], [], [], [], [], []
    events = []
    status, reason = DONE, ""
    wall0 = time.perf_counter()
    state = backend.reset(commander.spawn_pose())
    zero = (0.0, 0.0, 0.0)
    every = max(1, int(round(0.1 / dt)))  # progress at 10 Hz of robot time
    cmd: JointCommand | None = None
    began = False
    k = 0
    for k in range(n_ticks):
        t = k * dt
        tm = t - t_trot0
        trotting = tm >= 0.0
        if t >= ctrl.t_trot0 and not began:
            commander.begin(state)
            began = True
        u = commander.command(tm, state) if t >= ctrl.t_trot0 else zero
        cmd = ctrl.tick(t, state, u)
        if log is not None:
            log.tick(t, state, cmd)
        state = backend.step(cmd)
        if trotting:
            yaw = yaw_of(state.quat)
            ts.append(tm)
            us.append(ctrl.u)
            vs.append(body_velocity(state, yaw))
            poses.append((state.pos[0], state.pos[1], yaw))
            X, X_ref = commander.track(tm, state)
            xs.append(X)
            refs.append(X_ref)
            why = fall_reason(state, robot.fall_height, robot.fall_tilt)
            if why:
                status, reason = FELL, f"the robot fell at t = {tm:.2f} s: {why}"
                break
        if stop:
            status, reason = ABORTED, f"stopped at t = {tm:.2f} s: {stop.reason}"
            break
        if progress is not None and k % every == 0:
            progress(tm, mission.duration)
    if progress is not None:
        progress(min(max(0.0, (k + 1) * dt - t_trot0), mission.duration), mission.duration)
    trace = Trace(
        t=np.asarray(ts, dtype=float),
        u=np.asarray(us, dtype=float).reshape(-1, 3),
        v_body=np.asarray(vs, dtype=float).reshape(-1, 3),
        pose=np.asarray(poses, dtype=float).reshape(-1, 3),
        X=np.asarray(xs, dtype=float).reshape(-1, 3),
        X_ref=np.asarray(refs, dtype=float).reshape(-1, 3),
    )
    t_reached = trace.t[-1] if len(trace.t) else 0.0
    wall = time.perf_counter() - wall0
    return RunResult(status, reason, float(t_reached), (k + 1) * dt, wall, trace, events)
