"""Loading and validating mission files: one loader, one error style for every kind.

A mission is a YAML mapping::

    name: forward-0.5            # optional, defaults to the file name
    description: ...             # optional
    kind: velocity               # velocity (a script of commands)
    robot: a1                    # robots/a1.yaml, or a path
    controller: {t_s: 0.2}       # optional overrides of the robot's controller values
    sim: {friction: 0.6}         # optional overrides of the simulator settings
    segments:                    # velocity missions
      - {name: settle, duration: 2}
      - {name: go, duration: 8, vx: 0.5, ramp: 1.0}

Every problem is an InputError naming the file, the line and the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from trotcli.mission.velocity import Segment, VelocityScript
from trotcli.robot import Robot, resolve_robot, with_overrides
from trotcli.yamlfile import Section, read_yaml

KINDS = ("velocity",)


@dataclass
class Mission:
    path: str
    name: str
    kind: str
    description: str
    robot: Robot
    text: str  # the file as written (goes into the log)
    script: VelocityScript | None = None

    @property
    def duration(self) -> float:
        """Mission time (s), after the start-up."""
        return self.script.duration if self.script else 0.0


def load_mission(path: str | Path) -> Mission:
    """Read, validate and resolve a mission file (and its robot)."""
    path = Path(path)
    data, text = read_yaml(path)
    top = Section(data, path)
    name = top.string("name", path.stem)
    description = top.raw("description", "")
    if not isinstance(description, str):
        raise top.error("description", "must be text")
    kind = top.string("kind", choices=KINDS)
    robot_name = top.string("robot", "a1")
    robot = resolve_robot(
        robot_name,
        path.parent,
        top.error("robot", f"no robot file '{robot_name}' (looked for robots/{robot_name}.yaml)"),
    )
    ctrl = top.section("controller") if top.has("controller") else None
    sim = top.section("sim") if top.has("sim") else None
    robot = with_overrides(robot, ctrl, sim)
    mission = Mission(str(path), name, kind, description, robot, text)
    if kind == "velocity":
        mission.script = _velocity_script(top, robot)
    top.done()
    return mission


def _velocity_script(top: Section, robot: Robot) -> VelocityScript:
    lim = robot.limits
    limits = {"vx": (lim.vx, "m/s"), "vy": (lim.vy, "m/s"), "omega": (lim.omega, "rad/s")}
    segments: list[Segment] = []
    t = 0.0
    for item, where, line in top.items("segments"):
        sec = Section(item, top.path, where, line)
        name = sec.string("name", f"segment {len(segments)}")
        duration = sec.number("duration", positive=True, unit="s")
        u = []
        for key, (m, unit) in limits.items():
            v = sec.number(key, 0.0, unit=unit)
            if abs(v) > m:
                raise sec.error(
                    key,
                    f"{v:g} {unit} in segment '{name}' exceeds the {robot.name} limit "
                    f"|{key}| <= {m:g} {unit} (command_limits.{key} in {robot.source})",
                )
            u.append(v)
        ramp_raw = sec.raw("ramp", 0.0)
        if ramp_raw is True:
            ramp = duration
        elif ramp_raw is False:
            ramp = 0.0
        else:
            ramp = sec.number("ramp", 0.0, lo=0.0, unit="s")
            if ramp > duration:
                raise sec.error("ramp", f"{ramp:g} s is longer than the segment ({duration:g} s)")
        sec.done()
        segments.append(Segment(name, t, duration, (u[0], u[1], u[2]), ramp, line))
        t += duration
    return VelocityScript(segments)
