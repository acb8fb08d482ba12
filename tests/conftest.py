from pathlib import Path

import pytest

from trotcli.robot import load_robot, with_overrides

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def robot():
    return with_overrides(load_robot(ROOT / "robots" / "a1.yaml"), None, None)


@pytest.fixture(scope="session")
def urdf_path():
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "a1" / "a1.urdf"
