"""The driver never returns a state the robot is not in, or a reward it did not send.

Regression tests for the attack review's first finding: a reply shifted by one
byte (``[type][04][x][y][r][AB]``, e.g. a firmware that appends a checksum)
was taken as a valid reply for another cell with a made-up reward.
"""

from __future__ import annotations

import pytest
from robot_helpers import TIMEOUT, ScriptedRobot

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import ProtocolError, RobotError


def _shift_after_two(n: int, reply: bytes) -> bytes:
    """Two good exchanges, then every reply as [type][04][x][y][r][AB]."""
    return reply if n < 2 else reply[:1] + b"\x04" + reply[2:] + b"\xab"


def test_a_reply_shifted_by_one_byte_is_never_taken_for_another_cell():
    server = ScriptedRobot(cl.recorded_robot(), _shift_after_two, start="D1")
    try:
        with CrawlerRobot(server.url, timeout=TIMEOUT, startup_timeout=1.0) as robot:
            assert robot.label(robot.reset()[0]) == "D1"  # the two good exchanges
            with pytest.raises(ProtocolError):
                robot.step(Action.UP)  # the robot is at D0 with reward 0, not at A0 with -85
            assert server.firmware.cell == (0, 3)
            assert len([r for r in server.sent if r[0] == 0x1B]) == 1  # never repeated
            with pytest.raises(RobotError):  # every answer is shifted: no state is made up
                robot.reset()
    finally:
        server.close()


def test_one_shifted_walk_reply_is_a_protocol_error_and_the_state_stays_true():
    server = ScriptedRobot(cl.recorded_robot(),
                           lambda n, reply: _shift_after_two(n, reply) if n == 2 else reply,
                           start="D1")
    try:
        with CrawlerRobot(server.url, timeout=TIMEOUT, startup_timeout=1.0) as robot:
            robot.reset()
            with pytest.raises(ProtocolError, match="cannot be trusted"):
                robot.step(Action.UP)
            assert robot.label(robot.reset()[0]) == "D0"  # where the robot really is
    finally:
        server.close()


def test_a_stalled_servo_is_the_truth_without_a_second_question():
    """The robot replies with the cell it stood on (it did not move): taken as sent."""
    def stall(n, reply):
        return reply if n != 2 else reply[:2] + bytes((3, 1)) + reply[4:]  # still D1

    server = ScriptedRobot(cl.recorded_robot(), stall, start="D1")
    try:
        with CrawlerRobot(server.url, timeout=TIMEOUT, startup_timeout=1.0) as robot:
            robot.reset()
            state, reward, _, _, info = robot.step(Action.UP)
            assert (robot.label(state), reward, info["unexpected_state"]) == ("D1", 0.0, True)
            assert robot.stats.confirmations == 0 and robot.stats.commands == 3
    finally:
        server.close()


def test_after_a_failed_walk_the_link_asks_where_the_robot_is_before_it_walks_again():
    from crawlerlib.robot.driver import RobotLink
    from crawlerlib.robot.errors import RobotTimeout

    server = ScriptedRobot(cl.recorded_robot(), lambda n, reply: b"" if n == 1 else reply,
                           start="A3")
    try:
        with RobotLink(server.url, timeout=TIMEOUT) as link:
            with pytest.raises(RobotTimeout):
                link.walk(Action.RIGHT)
            with pytest.raises(RobotError, match="ask where it is first"):
                link.walk(Action.RIGHT)  # refused: nothing sent
            assert link.query_state().cell == (3, 1)  # the lost walk did move it to B3
            assert link.walk(Action.DOWN).cell == (4, 1)
            assert [r[0] for r in server.sent] == [0x1E, 0x1B, 0x1E, 0x1B]
    finally:
        server.close()
