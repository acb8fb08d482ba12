"""A backend in front of another: the base of the engine-agnostic disturbances.

Every attribute a disturbance does not change is the inner backend's, so a wrapped simulator
satisfies the same contract (trotcli.backends.base) and the runner cannot tell it is wrapped,
except by the one capability wrapping adds: ``true_state()``, the engine's exact state behind
the noise and the delays, which :class:`TruthTap` (the innermost wrapper) keeps for the log.
"""

from __future__ import annotations

from typing import Any

from trotcli.control.types import JointCommand, RobotState


class Wrapper:
    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> Any:  # only for what this class does not define
        return getattr(self.inner, name)

    @property
    def state_age(self) -> float:
        return self.inner.state_age

    def reset(self, start: tuple[float, float, float] | None = None) -> RobotState:
        return self.inner.reset(start)

    def step(self, cmd: JointCommand) -> RobotState:
        return self.inner.step(cmd)

    def warnings(self) -> list[str]:
        return self.inner.warnings()

    def stats(self) -> dict:
        return self.inner.stats()

    def close(self) -> None:
        self.inner.close()


class TruthTap(Wrapper):
    """Directly around the engine: keeps the engine's latest state, unchanged, for
    ``true_state()`` (the outer wrappers find it through ``__getattr__``), so the log and the
    fall test see the truth whatever the controller is shown."""

    def reset(self, start: tuple[float, float, float] | None = None) -> RobotState:
        self._truth = self.inner.reset(start)
        return self._truth

    def step(self, cmd: JointCommand) -> RobotState:
        self._truth = s = self.inner.step(cmd)
        return s

    def true_state(self) -> RobotState:
        """The engine's state as of the latest reset or step."""
        return self._truth
