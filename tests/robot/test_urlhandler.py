"""``crawler://``: pyserial's URL handler for a virtual robot in this process."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
from robot_helpers import TIMEOUT

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import PortError
from crawlerlib.robot.virtual import VirtualRobot


def test_plain_pyserial_speaks_to_a_named_robot_after_importing_the_handler():
    code = ("import serial, crawlerlib as cl, crawlerlib.robot.urlhandler\n"
            "from crawlerlib.robot.virtual import VirtualRobot\n"
            "with VirtualRobot(cl.recorded_robot(), transport='crawler', move_time=0, "
            "start='A3', name='bench') as robot:\n"
            "    port = serial.serial_for_url('crawler://bench', timeout=0.5)\n"
            "    port.write(bytes([0x1B, 1, 3]))\n"
            "    print(port.read(5).hex())\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)
    assert result.stdout.strip() == "1b03010311", result.stderr  # B3, +17


def test_a_url_with_options_makes_a_robot_of_its_own():
    with CrawlerRobot("crawler://?noise=0&move_time=0&start=A3", timeout=TIMEOUT) as env:
        assert env.label(env.reset()[0]) == "A3"
        assert env.step(Action.RIGHT)[:2] == (env.state_index("B3"), 17.0)
    with CrawlerRobot("crawler://?v1_only=1&move_time=0", timeout=TIMEOUT,
                      protocol="auto") as env:
        assert env.protocol_version == 1


def test_the_move_time_is_kept_without_a_thread():
    with CrawlerRobot("crawler://?noise=0&move_time=0.05&start=A3", timeout=TIMEOUT) as env:
        env.reset()
        started = time.monotonic()
        env.step(Action.RIGHT)
        env.step(Action.DOWN)
        assert time.monotonic() - started >= 0.1


@pytest.mark.parametrize("url, says", [
    ("crawler://nobody", "There is no serial port crawler://nobody"),
    ("crawler://?speed=3", "unknown option 'speed'"),
    ("crawler://?noise=loud", "noise='loud' is not a valid value"),
    ("crawler://?noise=-1", "noise must be between 0 and 100"),
])
def test_bad_urls_say_what_is_wrong(url, says):
    with pytest.raises(PortError, match=says):
        CrawlerRobot(url, timeout=TIMEOUT)


def test_one_connection_at_a_time_and_the_name_is_free_after_stop():
    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0,
                      name="solo") as virtual:
        assert virtual.url == "crawler://solo"
        with CrawlerRobot(virtual.url, timeout=TIMEOUT):
            with pytest.raises(PortError, match="is busy"):
                CrawlerRobot(virtual.url, timeout=TIMEOUT)
        with pytest.raises(ValueError, match="named 'solo' runs already"):
            VirtualRobot(cl.recorded_robot(), transport="crawler", name="solo").start()
    with VirtualRobot(cl.recorded_robot(), transport="crawler", name="solo"):
        pass
    with pytest.raises(PortError, match="no virtual robot called 'solo'"):
        CrawlerRobot("crawler://solo", timeout=TIMEOUT)


def test_raw_bytes_and_a_disconnect():
    import serial

    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0,
                      start="A3") as virtual:
        port = serial.serial_for_url(virtual.url, timeout=0.1)
        port.write(b"\xff" + protocol.state_frame())
        assert port.in_waiting == 5 and port.read(5) == b"\x1e\x03\x00\x03\x00"
        virtual.inject("disconnect")
        port.write(protocol.state_frame())
        with pytest.raises(serial.SerialException, match="dropped the line"):
            port.read(5)
        port.close()
        again = serial.serial_for_url(virtual.url, timeout=0.1)  # re-plugged
        again.write(protocol.state_frame())
        assert again.read(5) == b"\x1e\x03\x00\x03\x00"
        again.close()
