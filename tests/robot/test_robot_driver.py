"""The real driver against the in-process virtual robot (``crawler://``), with every fault.

Each fault must give either the correct result or the documented exception,
within its timeout, and never a wrong state: after the fault the driver's
state (asked again with reset()) is the virtual robot's own.
"""

from __future__ import annotations

import errno
import time

import pytest
import serial
from robot_helpers import SLACK, TIMEOUT, assert_in_sync, random_steps, walks

from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.driver import RobotLink
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import (
    PortError,
    ProtocolError,
    RobotDisconnected,
    RobotError,
    RobotTimeout,
)
from crawlerlib.robot.ports import explain_open_error, open_port
from crawlerlib.robot.virtual import VirtualRobot

WALK, STATE = protocol.WALK_AND_RETURN, protocol.GET_CURRENT_STATE


class Timer:
    def __enter__(self):
        self.start = time.monotonic()
        return self

    def __exit__(self, *exc):
        self.elapsed = time.monotonic() - self.start


def test_correct_steps_agree_with_the_robots_own_log(robot, virtual):
    robot.reset()
    steps = random_steps(robot, 200)
    log = [(e.before, e.action, e.reward, e.after) for e in walks(virtual)]
    assert steps == log
    assert robot.stats.timeouts == robot.stats.protocol_errors == robot.stats.retries == 0
    assert robot.stats.commands == 202  # the startup query, reset's query and 200 walks


def test_the_log_records_every_byte(robot):
    robot.reset()
    robot.step(Action.RIGHT)
    assert [(r.direction, r.data) for r in list(robot.log)[-2:]] == [
        ("tx", b"\x1b\x01\x03"), ("rx", b"\x1b\x03\x01\x03\x11")]  # A3 → B3, +17


# --- dropped replies ------------------------------------------------------------------------

def test_a_dropped_walk_reply_times_out_in_time_and_is_not_invented(robot, virtual):
    robot.reset()
    virtual.inject("drop", command=WALK)
    with Timer() as timer, pytest.raises(RobotTimeout, match="did not answer WALK_AND_RETURN"):
        robot.step(Action.RIGHT)
    assert timer.elapsed < TIMEOUT + SLACK
    with pytest.raises(RobotError, match="call reset"):
        robot.step(Action.LEFT)
    assert_in_sync(robot, virtual)  # the robot did move to B3: reset() says so


def test_a_dropped_state_reply_is_retried(robot, virtual):
    virtual.inject("drop", command=STATE)
    state, _ = robot.reset()
    assert robot.cell(state) == virtual.firmware.cell
    assert robot.stats.retries == 1 and robot.stats.timeouts == 1


def test_a_robot_that_stops_answering_gives_up_after_the_retries(robot, virtual):
    virtual.inject("drop", count=3, command=STATE)
    with Timer() as timer, pytest.raises(RobotTimeout):
        robot.reset()
    # Three attempts of TIMEOUT each, plus a quiet-line check before each retry.
    assert timer.elapsed < 3 * (TIMEOUT + SLACK) + 2 * TIMEOUT
    assert robot.stats.retries == 2
    assert_in_sync(robot, virtual)


# --- corrupted bytes ------------------------------------------------------------------------

@pytest.mark.parametrize("byte, value", [(1, 4), (2, 9), (3, 200)])
def test_a_broken_walk_reply_is_a_protocol_error(robot, virtual, byte, value):
    robot.reset()
    virtual.inject("corrupt", command=WALK, byte=byte, value=value)
    with Timer() as timer, pytest.raises(ProtocolError):
        robot.step(Action.RIGHT)
    assert timer.elapsed < TIMEOUT + SLACK
    assert_in_sync(robot, virtual)


def test_a_plausible_but_wrong_position_is_caught_by_asking_again(robot, virtual):
    robot.reset()  # A3; RIGHT goes to B3 (x=1): the damaged reply says x=2, still on the grid
    virtual.inject("corrupt", command=WALK, byte=2, value=2)
    with pytest.raises(ProtocolError, match="damaged on the way"):
        robot.step(Action.RIGHT)
    assert robot.stats.confirmations == 1
    assert_in_sync(robot, virtual)


def test_any_type_byte_is_accepted_by_default_but_not_when_strict(virtual):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT) as lenient:
        lenient.reset()
        virtual.inject("corrupt", command=WALK, byte=0, value=0x00)
        assert lenient.step(Action.RIGHT)[:2] == (lenient.state_index("B3"), 17.0)
    with CrawlerRobot(virtual.url, timeout=TIMEOUT, strict=True) as strict:
        strict.reset()
        strict.step(Action.LEFT)  # the echo is there: fine
        virtual.inject("corrupt", command=WALK, byte=0, value=0x00)
        with pytest.raises(ProtocolError, match="not a valid reply"):
            strict.step(Action.RIGHT)
        assert_in_sync(strict, virtual)


def test_a_corrupt_state_reply_is_retried(robot, virtual):
    virtual.inject("corrupt", command=STATE, byte=3, value=99)
    state, _ = robot.reset()
    assert robot.cell(state) == virtual.firmware.cell and robot.stats.retries == 1


def test_a_flipped_reward_bit_cannot_be_detected(robot, virtual):
    """The documented limit of the protocol (no checksum, docs/protocol.md): the reward byte
    is taken as sent. Every other byte is checked (the tests above)."""
    robot.reset()
    virtual.inject("corrupt", command=WALK, byte=4)  # 17 → 16
    assert robot.step(Action.RIGHT)[1] == 16.0
    assert walks(virtual)[-1].reward == 17


# --- delays ---------------------------------------------------------------------------------

def test_a_short_delay_is_only_a_slower_step(robot, virtual):
    robot.reset()
    virtual.inject("delay", seconds=TIMEOUT / 2, command=WALK)
    assert robot.step(Action.RIGHT)[:2] == (robot.state_index("B3"), 17.0)


def test_a_late_reply_is_a_timeout_and_never_mistaken_for_the_next_answer(robot, virtual):
    robot.reset()
    virtual.inject("delay", seconds=TIMEOUT * 1.5, command=WALK)
    with Timer() as timer, pytest.raises(RobotTimeout):
        robot.step(Action.RIGHT)
    assert timer.elapsed < TIMEOUT + SLACK
    assert_in_sync(robot, virtual)


# --- garbage and torn frames ----------------------------------------------------------------

def test_garbage_before_a_reply_is_skipped_and_the_reply_confirmed(robot, virtual):
    robot.reset()
    virtual.inject("garbage", command=WALK, data=b"\x00\xff\x03\x07noise\r\n")
    assert robot.step(Action.RIGHT)[:2] == (robot.state_index("B3"), 17.0)
    assert robot.stats.resyncs == 1 and robot.stats.confirmations == 1
    assert robot.stats.junk_bytes >= 9
    assert_in_sync(robot, virtual)


def test_a_fake_reply_in_the_garbage_does_not_become_the_state(robot, virtual):
    robot.reset()
    fake = protocol.reply_frame(WALK, 4, 0, 99)  # "E0, +99"
    virtual.inject("garbage", command=WALK, data=fake)
    with pytest.raises(ProtocolError, match="damaged on the way"):
        robot.step(Action.RIGHT)
    assert_in_sync(robot, virtual)


def test_garbage_on_a_state_query_is_confirmed_by_a_second_query(robot, virtual):
    virtual.inject("garbage", command=STATE, data=b"crawler ready\r\n")
    state, _ = robot.reset()
    assert robot.cell(state) == virtual.firmware.cell and robot.stats.commands == 3


def test_noise_between_commands_is_thrown_away(robot, virtual):
    robot.reset()
    virtual.send_raw(b"\x1b\x03\x00\x00\x05 stray bytes")  # even a valid-looking frame
    deadline = time.monotonic() + 2  # wait until they are there (sent in one piece)
    while not robot.link._serial.in_waiting and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.01)
    assert robot.step(Action.RIGHT)[:2] == (robot.state_index("B3"), 17.0)
    assert robot.stats.junk_bytes == 17


def test_a_torn_walk_reply_is_a_protocol_error(robot, virtual):
    robot.reset()
    virtual.inject("torn", keep=3, command=WALK)
    with Timer() as timer, pytest.raises(ProtocolError, match="incomplete reply"):
        robot.step(Action.RIGHT)
    assert timer.elapsed < TIMEOUT + SLACK
    assert_in_sync(robot, virtual)


def test_a_torn_state_reply_is_retried(robot, virtual):
    virtual.inject("torn", keep=2, command=STATE)
    state, _ = robot.reset()
    assert robot.cell(state) == virtual.firmware.cell and robot.stats.retries == 1


# --- disconnects ----------------------------------------------------------------------------

@pytest.mark.parametrize("before_move", [False, True])
def test_a_disconnect_is_reported_and_the_robot_can_be_reconnected(robot, virtual, before_move):
    robot.reset()
    virtual.inject("disconnect", command=WALK, before_move=before_move)
    with Timer() as timer, pytest.raises(RobotDisconnected, match="reconnect"):
        robot.step(Action.RIGHT)
    assert timer.elapsed < TIMEOUT + SLACK
    with pytest.raises(RobotError):
        robot.step(Action.RIGHT)
    with pytest.raises(RobotDisconnected):
        robot.link.query_state()
    robot.reconnect()
    assert_in_sync(robot, virtual)
    moved = "B3" if not before_move else "A3"
    assert walks(virtual)[0].after == robot.cell(robot.state_index(moved))


# --- opening the port -----------------------------------------------------------------------

def test_an_arduino_that_restarts_on_open_is_waited_for():
    with VirtualRobot(_world(), transport="crawler", move_time=0, boot_time=0.3,
                      banner=b"crawler firmware 1.0\r\n", start="B2") as virtual:
        with Timer() as timer:
            env = CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=2.0)
        assert 0.25 < timer.elapsed < 2.0
        assert env.label(env.state) == "B2"
        env.close()
        virtual.reboot()
        with pytest.raises(RobotTimeout, match="Arduino restarts when its port opens"):
            CrawlerRobot(virtual.url, timeout=0.05, startup_timeout=0.1)
        # The failed attempt did not keep the port: it opens again at once.
        CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=2.0).close()


def test_no_such_port_lists_the_ports_that_exist():
    with pytest.raises(PortError, match="There is no serial port /dev/ttyNOPE"):
        CrawlerRobot("/dev/ttyNOPE")


def test_a_port_held_by_another_program_is_busy(virtual):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT):
        with pytest.raises(PortError, match="is busy: another program holds it"):
            CrawlerRobot(virtual.url, timeout=TIMEOUT)


def test_nothing_listening_on_a_socket():
    with VirtualRobot(_world(), transport="tcp", move_time=0) as virtual:
        url = virtual.url
    with pytest.raises(PortError, match="Nothing answers at socket://.*virtual robot"):
        CrawlerRobot(url)


def test_bad_port_names_and_settings():
    with pytest.raises(PortError, match="cannot open 'nope://x'"):
        CrawlerRobot("nope://x")
    with pytest.raises(ValueError, match="port must be a device name or URL"):
        open_port("", 19200, timeout=0.1, write_timeout=0.1)
    with pytest.raises(ValueError, match="timeout must be"):
        RobotLink("loop://", timeout=0)
    with pytest.raises(ValueError, match="retries must be"):
        RobotLink("loop://", retries=-1)


def test_advice_for_permission_and_access_errors():
    denied = serial.SerialException(errno.EACCES, "could not open port /dev/ttyUSB0: "
                                                  "[Errno 13] Permission denied")
    text = explain_open_error("/dev/ttyUSB0", denied, platform="linux")
    assert "dialout" in text and "usermod" in text and "log out" in text
    windows = serial.SerialException("could not open port 'COM3': PermissionError(13, "
                                     "'Access is denied.', None, 5)")
    assert "is busy" in explain_open_error("COM3", windows, platform="win32")
    missing = serial.SerialException("could not open port 'COM9': FileNotFoundError(2, "
                                     "'The system cannot find the file specified.', None, 2)")
    assert "There is no serial port COM9" in explain_open_error("COM9", missing, "win32")


def test_a_loop_back_is_not_a_robot():
    with RobotLink("loop://", timeout=TIMEOUT, retries=0, startup_timeout=0) as link:
        with Timer() as timer, pytest.raises(ProtocolError):
            link.query_state()  # our own command comes back: not a reply
        assert timer.elapsed < TIMEOUT + SLACK
    with pytest.raises(RobotDisconnected, match="closed"):
        link.query_state()


# --- the other command ----------------------------------------------------------------------

def test_set_servo_position_reaches_the_firmware(robot, virtual):
    reply = robot.set_servo_position(2, 100, 116, 6, 100, 116)
    assert reply.cell == virtual.firmware.cell
    assert virtual.firmware.servos == (2, 100, 116, 6, 100, 116)
    assert robot.set_servo_position(2, 90, 110, 6, 90, 110, wait_reply=False) is None
    robot.reset()  # the unread reply is thrown away, the next answer is the right one
    assert robot.cell(robot.state) == virtual.firmware.cell
    assert virtual.firmware.servos == (2, 90, 110, 6, 90, 110)


def _world():
    import crawlerlib as cl

    return cl.recorded_robot()



@pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated:DeprecationWarning")
def test_a_robot_shared_over_rfc2217():
    from robot_helpers import RFC2217Bridge

    # The bridge reaches the robot over a socket: a pty has no modem lines for RFC 2217 to report.
    with VirtualRobot(_world(), transport="tcp", move_time=0, start="A3") as virtual:
        bridge = RFC2217Bridge(virtual.url)
        try:
            with CrawlerRobot(bridge.url, timeout=1.0) as env:
                assert env.label(env.reset()[0]) == "A3"
                assert env.step(Action.RIGHT)[:2] == (env.state_index("B3"), 17.0)
                assert env.step(Action.DOWN)[:2] == (env.state_index("B4"), 20.0)
        finally:
            bridge.close()
