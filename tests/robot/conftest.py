"""Fixtures: a virtual robot on a real pty or TCP socket, and the real driver connected to it.

The virtual robot is backed by the recorded robot's reward table (whole ticks,
deterministic), starts in A3 and moves in zero time, so the tests are fast and
every reward is known. Timeouts are short (0.5 s) to keep the suite quick, yet long enough that a busy
machine does not turn a correct reply into a timeout.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from robot_helpers import TIMEOUT

import crawlerlib as cl
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.virtual import VirtualRobot


@pytest.fixture(autouse=True)
def no_pause_after_closing_a_socket(monkeypatch):
    """pyserial sleeps 0.3 s after closing a socket:// port ("give the server some time");
    our virtual robot needs none, and the suite would spend seconds on it."""
    from serial.urlhandler import protocol_socket

    monkeypatch.setattr(protocol_socket, "time", SimpleNamespace(sleep=lambda seconds: None))


@pytest.fixture(params=["pty", "tcp"])
def transport(request) -> str:
    return request.param


@pytest.fixture
def virtual(transport, tmp_path):
    link = tmp_path / "crawler" if transport == "pty" else None
    with VirtualRobot(cl.recorded_robot(), transport=transport, move_time=0, start="A3",
                      link=link) as robot:
        yield robot
    assert robot.error is None, f"the virtual robot's thread failed: {robot.error!r}"


@pytest.fixture
def robot(virtual):
    env = CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=1.0)
    yield env
    env.close()

