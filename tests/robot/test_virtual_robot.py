"""The virtual robot: firmware behaviour, byte for byte, on a raw pty and a raw socket."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from robot_helpers import TIMEOUT

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import PortError
from crawlerlib.robot.protocol import Command
from crawlerlib.robot.virtual import Firmware, VirtualRobot


def test_firmware_walks_and_replies_like_the_protocol_says():
    firmware = Firmware(cl.recorded_robot(), start="A3")
    reply, entry = firmware.execute(Command(protocol.WALK_AND_RETURN, bytes([Action.RIGHT])))
    assert reply == b"\x1b\x03\x01\x03\x11"  # B3 (x=1, y=3), +17
    assert (entry.before, entry.after, entry.reward, entry.action) == ((3, 0), (3, 1), 17, 3)
    reply, _ = firmware.execute(Command(protocol.GET_CURRENT_STATE, b""))
    assert reply == b"\x1e\x03\x01\x03\x00"


@pytest.mark.parametrize("action", [Action.DOWN, 7])
def test_firmware_ignores_impossible_moves_and_unknown_actions(action):
    firmware = Firmware(cl.recorded_robot(), start="A4")
    reply, entry = firmware.execute(Command(protocol.WALK_AND_RETURN, bytes([action])))
    assert reply == b"\x1b\x03\x00\x04\x00" and entry.after == (4, 0)


def test_firmware_clamps_big_rewards_to_a_signed_byte():
    rewards = np.zeros((2, 2, 4))
    rewards[0, 0, Action.RIGHT], rewards[0, 1, Action.LEFT] = 300.0, -300.0
    firmware = Firmware(cl.GridWorld(2, 2, rewards))
    assert firmware.execute(Command(protocol.WALK_AND_RETURN, b"\x03"))[0][4] == 127
    assert firmware.execute(Command(protocol.WALK_AND_RETURN, b"\x02"))[0][4] == 0x80  # −128


def test_firmware_remembers_the_servo_settings():
    firmware = Firmware(cl.recorded_robot())
    frame = protocol.servo_frame(2, 100, 116, 6, 100, 116)
    (command,) = protocol.CommandParser().feed(frame)
    reply, _ = firmware.execute(command)
    assert reply == b"\x20\x03\x00\x00\x00" and firmware.servos == (2, 100, 116, 6, 100, 116)


def _exchange_raw(write, read, data: bytes, n: int) -> bytes:
    write(data)
    got = b""
    deadline = time.monotonic() + 1.0
    while len(got) < n and time.monotonic() < deadline:
        got += read()
    return got


def test_byte_for_byte_on_a_raw_pty_without_pyserial():
    with VirtualRobot(cl.recorded_robot(), move_time=0, start="A3") as virtual:
        fd = os.open(virtual.url, os.O_RDWR | os.O_NOCTTY)
        try:
            def read():
                ready, _, _ = select.select([fd], [], [], 0.1)
                return os.read(fd, 64) if ready else b""

            def write(data):
                os.write(fd, data)

            # Noise first: the firmware drops what cannot start a command.
            assert _exchange_raw(write, read, b"\xff\x42" + protocol.walk_frame(Action.RIGHT),
                                 5) == b"\x1b\x03\x01\x03\x11"
            assert _exchange_raw(write, read, protocol.state_frame(), 5) == b"\x1e\x03\x01\x03\x00"
        finally:
            os.close(fd)


def test_byte_for_byte_on_a_raw_socket_and_half_commands_are_forgotten():
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, start="A3",
                      frame_timeout=0.05) as virtual:
        with socket.create_connection((virtual.host, virtual.port), timeout=1) as sock:
            sock.sendall(b"\x1b")  # a walk whose action byte never comes
            time.sleep(0.15)
            assert _exchange_raw(sock.sendall, lambda: sock.recv(64), protocol.state_frame(),
                                 5) == b"\x1e\x03\x00\x03\x00"
        # The next client is served too, the robot where the last one left it.
        with socket.create_connection((virtual.host, virtual.port), timeout=1) as sock:
            assert _exchange_raw(sock.sendall, lambda: sock.recv(64),
                                 protocol.walk_frame(Action.DOWN), 5) == b"\x1b\x03\x00\x04\x13"
        assert virtual.connections == 2


@pytest.mark.parametrize("transport", ["crawler", "pty", "tcp"])
def test_a_walk_takes_the_servo_move_time(transport):
    with VirtualRobot(cl.recorded_robot(), transport=transport, move_time=0.05) as virtual:
        with CrawlerRobot(virtual.url, timeout=TIMEOUT) as env:
            env.reset()
            started = time.monotonic()
            env.step(Action.DOWN)
            env.step(Action.DOWN)
            assert 0.1 <= time.monotonic() - started < 0.1 + TIMEOUT


def test_bad_settings_and_fault_options_are_explained():
    with pytest.raises(ValueError, match="transport must be one of 'pty', 'tcp', 'crawler'"):
        VirtualRobot(cl.recorded_robot(), transport="usb")
    with pytest.raises(ValueError, match="move_time must be between 0 and 60"):
        VirtualRobot(cl.recorded_robot(), move_time=-1)
    robot = VirtualRobot(cl.recorded_robot())
    with pytest.raises(ValueError, match="kind must be one of 'drop'"):
        robot.inject("explode")
    with pytest.raises(ValueError, match="unknown fault option.*bite"):
        robot.inject("corrupt", bite=3)
    with pytest.raises(ValueError, match="byte must be between 0 and 7"):
        robot.inject("corrupt", byte=8)


def _start_command_line(*args):
    # noise 0 and move time 0: the exact recorded rewards, at once
    process = subprocess.Popen([sys.executable, "-m", "crawlerlib.robot.virtual",
                                "--move-time", "0", "--noise", "0", *args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    assert line.startswith("Virtual crawler robot on "), process.stderr.read()
    return process, line.split(" on ", 1)[1].split()[0]


@pytest.mark.parametrize("args", [["--recorded", "--start", "A3"],
                                  ["--recorded", "--start", "A3", "--tcp", "0"]])
def test_the_command_line_serves_until_ctrl_c(args):
    process, url = _start_command_line(*args)
    try:
        assert url.startswith("/dev/") if "--tcp" not in args else url.startswith("socket://")
        with CrawlerRobot(url, timeout=1.0) as env:
            assert env.label(env.reset()[0]) == "A3"
            assert env.step(Action.RIGHT)[1] == 17.0
    finally:
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=10)
    assert process.returncode == 0, err
    assert "stopped" in out


def test_the_command_line_names_a_bad_choice(tmp_path, capsys):
    from crawlerlib.robot.virtual import main

    (tmp_path / "sim.json").write_text("{}")
    for args, says in [(["--recorded", "--sim", "x.json"], "--recorded and --sim"),
                       (["--noise", "-1"], "noise must be between 0 and 100, got -1"),
                       (["--sim", str(tmp_path / "sim.json")], "sim.json")]:
        with pytest.raises(SystemExit) as exit_:
            main(["--tcp", "0", *args])
        assert exit_.value.code == 2
        assert says in capsys.readouterr().err


def _read_notice(sock) -> bytes:
    got = b""
    while len(got) < len(protocol.BUSY_NOTICE):
        data = sock.recv(256)
        if not data:
            break
        got += data
    return got


def test_a_second_tcp_client_is_told_the_robot_is_busy_and_the_driver_says_so():
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, start="A3") as virtual:
        with socket.create_connection((virtual.host, virtual.port), timeout=2) as idle:
            idle.sendall(protocol.state_frame())
            assert idle.recv(5) == b"\x1e\x03\x00\x03\x00"  # connected, and then idle
            with socket.create_connection((virtual.host, virtual.port), timeout=2) as second:
                second.sendall(protocol.state_frame())  # its first request gets the notice
                assert _read_notice(second) == protocol.BUSY_NOTICE
            with pytest.raises(PortError, match="is busy: another client is connected"):
                CrawlerRobot(virtual.url, timeout=TIMEOUT)
            assert virtual.server.refused == 2
        # Once the idle client has left, the next one is served.
        with CrawlerRobot(virtual.url, timeout=TIMEOUT) as env:
            assert env.label(env.reset()[0]) == "A3"
        assert virtual.connections == 2


def test_the_robots_log_keeps_only_the_newest_entries():
    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0, start="A3",
                      log_size=50) as virtual:
        with CrawlerRobot(virtual.url, timeout=TIMEOUT) as env:
            env.reset()
            for _ in range(100):
                env.step(Action.DOWN)
                env.step(Action.UP)
        assert len(virtual.log) == 50 and virtual.log.dropped == 202 - 50
        assert [e.action for e in virtual.log[-2:]] == [Action.DOWN, Action.UP]
    with pytest.raises(ValueError, match="log_size must be at least 1"):
        VirtualRobot(cl.recorded_robot(), log_size=0)


def test_the_default_log_is_capped():
    from crawlerlib.robot.core import LOG_SIZE

    assert VirtualRobot(cl.recorded_robot()).log.maxlen == LOG_SIZE == 10_000


@pytest.mark.parametrize("transport", ["crawler", "pty", "tcp"])
def test_a_stopped_robot_starts_again(transport):
    robot = VirtualRobot(cl.recorded_robot(), transport=transport, move_time=0, start="A3")
    for _ in range(2):
        with robot:
            assert robot.running
            with CrawlerRobot(robot.url, timeout=TIMEOUT) as env:
                assert env.label(env.reset()[0]) == "A3"
        assert not robot.running
