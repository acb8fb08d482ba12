"""State estimation: the trunk's pose and velocity from the legs and the IMU (pure computation).

:class:`~trotcli.estimation.base.Estimator` is the interface; :class:`LinearKalmanFilter` (the
default) and :class:`OdometryEstimator` (leg odometry, kept for comparison) implement it.
"""

from trotcli.estimation.base import Estimate, Estimator, Sensors
from trotcli.estimation.kf import LinearKalmanFilter
from trotcli.estimation.odometry import OdometryEstimator

ESTIMATORS = ("kf", "odometry")

__all__ = [
    "ESTIMATORS",
    "Estimate",
    "Estimator",
    "LinearKalmanFilter",
    "OdometryEstimator",
    "Sensors",
    "make_estimator",
]


def make_estimator(name: str, robot, **kw) -> Estimator:
    """``kf`` (:class:`LinearKalmanFilter`) or ``odometry`` (:class:`OdometryEstimator`)."""
    if name == "kf":
        return LinearKalmanFilter(robot, **kw)
    if name == "odometry":
        return OdometryEstimator(robot, **kw)
    raise ValueError(f"unknown estimator '{name}' (choose from {', '.join(ESTIMATORS)})")
