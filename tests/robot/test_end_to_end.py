"""The whole path, end to end: the real driver over a real pseudo-terminal and a real socket.

The unit tests run on the in-process ``crawler://`` port; these run a chosen
few of them over the two transports a class uses (a pty looks like the USB
adapter of a real robot, a socket like a robot shared over the network), one
class each. The robot is exact (``noise=0, move_time=0``) so every reward is known.
"""

from __future__ import annotations

import pytest
from robot_helpers import TIMEOUT, assert_in_sync, random_steps, walks

from conftest import exact_robot
from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import (
    PortError,
    ProtocolError,
    RobotDisconnected,
    RobotError,
    RobotTimeout,
)

WALK = protocol.WALK_AND_RETURN


class EndToEnd:
    """The tests both transports must pass; a subclass names its ``transport``."""

    transport = ""

    def options(self, tmp_path) -> dict:
        return {}

    @pytest.fixture
    def virtual(self, tmp_path):
        with exact_robot(self.transport, **self.options(tmp_path)) as robot:
            yield robot
        assert robot.error is None, f"the virtual robot failed: {robot.error!r}"

    @pytest.fixture(params=[1, 2], ids=["v1", "v2"])
    def robot(self, virtual, request):
        env = CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=1.0,
                           protocol=request.param)
        assert env.protocol_version == request.param
        yield env
        env.close()

    def test_steps_agree_with_the_robots_own_log(self, robot, virtual):
        robot.reset()
        steps = random_steps(robot, 100)
        assert steps == [(e.before, e.action, e.reward, e.after) for e in walks(virtual)]
        assert robot.stats.timeouts == robot.stats.protocol_errors == robot.stats.retries == 0

    def test_a_dropped_walk_reply_is_a_timeout_and_reset_finds_the_robot(self, robot, virtual):
        robot.reset()
        virtual.inject("drop", command=WALK)
        with pytest.raises(RobotTimeout):
            robot.step(Action.RIGHT)
        assert_in_sync(robot, virtual)

    def test_damage_is_an_error_never_a_wrong_state(self, robot, virtual):
        robot.reset()
        virtual.inject("corrupt", command=WALK, byte=2, value=2)  # another cell on the grid
        with pytest.raises(ProtocolError):
            robot.step(Action.RIGHT)
        assert_in_sync(robot, virtual)

    def test_garbage_before_a_reply_is_skipped(self, robot, virtual):
        robot.reset()
        virtual.inject("garbage", command=WALK, data=b"\x00\xff\x03\x07noise\r\n")
        assert robot.step(Action.RIGHT)[:2] == (robot.state_index("B3"), 17.0)
        assert_in_sync(robot, virtual)

    def test_a_disconnect_is_reported_and_the_robot_can_be_reconnected(self, robot, virtual):
        robot.reset()
        virtual.inject("disconnect", command=WALK)
        with pytest.raises(RobotDisconnected, match="reconnect"):
            robot.step(Action.RIGHT)
        robot.reconnect()
        assert_in_sync(robot, virtual)
        assert walks(virtual)[0].after == (3, 1)  # the lost walk did move it to B3

    def test_an_arduino_that_restarts_on_open_is_waited_for(self, tmp_path):
        with exact_robot(self.transport, boot_time=0.3, banner=b"crawler firmware 1.0\r\n",
                         start="B2", **self.options(tmp_path)) as virtual:
            with CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=2.0,
                              protocol="auto") as env:
                assert env.label(env.state) == "B2" and env.protocol_version == 2

    def test_auto_falls_back_to_v1_on_a_v1_robot(self, tmp_path):
        with exact_robot(self.transport, v1_only=True, **self.options(tmp_path)) as virtual:
            with CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol="auto") as env:
                assert env.protocol_version == 1
                env.reset()
                assert env.step(Action.RIGHT)[:2] == (env.state_index("B3"), 17.0)
            with pytest.raises(RobotError, match="does not speak protocol v2"):
                CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol=2)


class TestPty(EndToEnd):
    """A pseudo-terminal: a real serial device, opened exclusively, with a stable link name."""

    transport = "pty"

    def options(self, tmp_path) -> dict:
        return {"link": tmp_path / "crawler"}

    def test_a_port_held_by_another_program_is_busy(self, virtual):
        with CrawlerRobot(virtual.url, timeout=TIMEOUT):
            with pytest.raises(PortError, match="is busy: another program holds it"):
                CrawlerRobot(virtual.url, timeout=TIMEOUT)


class TestTcp(EndToEnd):
    """``socket://``: a robot shared over the network, one client at a time."""

    transport = "tcp"
