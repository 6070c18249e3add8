"""Fixtures: a virtual robot in this process (``crawler://``) and the real driver connected to it.

The virtual robot is backed by the recorded robot's reward table with no
noise and zero move time (``noise=0, move_time=0``: every reward is known
exactly and the tests are fast), and starts in A3. The unit tests of the
driver run on the in-process ``crawler://`` port, which needs no pty, socket
or thread; ``test_end_to_end.py`` runs the same driver over a real pty and a
real socket. Timeouts are short (0.5 s) to keep the suite quick, yet long
enough that a busy machine does not turn a correct reply into a timeout.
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


def exact_robot(transport: str = "crawler", **options) -> VirtualRobot:
    """The recorded robot without noise or move time, in A3 (exact rewards, fast tests)."""
    options.setdefault("start", "A3")
    return VirtualRobot(cl.recorded_robot(), transport=transport, move_time=0, **options)


@pytest.fixture
def virtual():
    with exact_robot() as robot:
        yield robot
    assert robot.error is None, f"the virtual robot failed: {robot.error!r}"


@pytest.fixture
def robot(virtual):
    env = CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=1.0)
    yield env
    env.close()
