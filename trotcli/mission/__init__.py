"""Missions: YAML files that say what the robot should do, loaded and checked before running."""

from trotcli.mission.load import Mission, load_mission

__all__ = ["Mission", "load_mission"]
