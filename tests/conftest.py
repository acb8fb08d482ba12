import ipaddress
import socket
from pathlib import Path

import pytest

from trotcli.robot import load_robot, with_overrides

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def robot():
    """robots/a1.yaml as the PyBullet engine runs it (its controller overrides applied)."""
    from trotcli.backends import engine_robot

    a1 = load_robot(ROOT / "robots" / "a1.yaml")
    return with_overrides(engine_robot(a1, "pybullet"), None, None)


@pytest.fixture(scope="session")
def urdf_path():
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "a1" / "a1.urdf"


@pytest.fixture(autouse=True)
def loopback_only(monkeypatch):
    """No test sends a datagram to anything but loopback, whatever the code under test does;
    and the UDP backend refuses non-loopback addresses before a socket exists."""
    monkeypatch.setenv("TROT_UDP_LOOPBACK_ONLY", "1")
    real = socket.socket.sendto

    def guarded(self, data, *args):
        host = args[-1][0]
        if not ipaddress.ip_address(socket.gethostbyname(host)).is_loopback:
            raise AssertionError(f"a test tried to send to {args[-1]}: only 127.0.0.1 is allowed")
        return real(self, data, *args)

    monkeypatch.setattr(socket.socket, "sendto", guarded)
