"""A flood of junk never holds a step: it returns or raises within its timeout plus one margin.

Regression tests for the attack review's second finding: the driver's
stale-byte loop had no deadline (and drained one byte per pass on
``socket://``), so a flood held ``step()`` for as long as it lasted. Each
flood here is bounded (at most ``FLOOD_BYTES`` and ``FLOOD_SECONDS``), so the
old driver returned only when the flood ended, well after the bound. The time
is measured only as a bound ("returned within timeout + margin"), which is a
correctness property, not a speed test.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time
import tty

import numpy as np
import pytest
from robot_helpers import TIMEOUT

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot.driver import STEP_MARGIN
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import RobotError
from crawlerlib.robot.protocol import FrameParser
from crawlerlib.robot.virtual import Firmware

FLOOD_SECONDS = 3.0
CHUNK = 16384
#: A chunk every 20 ms: about 800 kB/s, at most 2.5 MB in all.
FLOOD_PAUSE = 0.02
FLOOD_BYTES = int(CHUNK * FLOOD_SECONDS / FLOOD_PAUSE)


def _junk(kind: str) -> bytes:
    if kind == "random":
        return np.random.default_rng(0).integers(0, 256, CHUNK, dtype=np.uint8).tobytes()
    return b"\x1b\x03" * (CHUNK // 2)  # every other byte looks like a reply's length byte


class FloodingRobot:
    """A robot on a pty or a socket that answers commands and floods junk when told to.

    The flood (``CHUNK`` bytes every ``FLOOD_PAUSE``) stops after ``FLOOD_BYTES`` or
    ``FLOOD_SECONDS``, whichever comes first.
    """

    def __init__(self, transport: str, junk: bytes, *, pause: float = FLOOD_PAUSE,
                 limit: int = FLOOD_BYTES):
        self.firmware = Firmware(cl.recorded_robot(), start="A3")
        self.parser = FrameParser()  # v1 and v2
        self.junk = junk
        self.pause, self.limit = pause, limit
        self.flooding = threading.Event()
        self.flood_over = threading.Event()
        self.flood_stop = threading.Event()
        self.stopped = threading.Event()
        self.lock = threading.Lock()
        self.flooded = 0
        self.transport = transport
        if transport == "pty":
            self.master, self.slave = os.openpty()
            tty.setraw(self.master)
            self.url = os.ttyname(self.slave)
            self._send = self._write_pty
            self._recv = lambda: os.read(self.master, 4096)
        else:
            self.listener = socket.create_server(("127.0.0.1", 0))
            self.url = f"socket://127.0.0.1:{self.listener.getsockname()[1]}"
            self.conn = None
            self._send = lambda data: self.conn.sendall(data)
            self._recv = lambda: self.conn.recv(4096)
        self.threads = [threading.Thread(target=self._answer, daemon=True),
                        threading.Thread(target=self._flood, daemon=True)]
        for thread in self.threads:
            thread.start()

    def _write_pty(self, data: bytes) -> None:
        """Write all of ``data``, without blocking past the robot's closing."""
        view = memoryview(data)
        while view and not self.stopped.is_set():
            _, writable, _ = select.select([], [self.master], [], 0.05)
            if writable:
                view = view[os.write(self.master, view[:1024]):]

    def _connected(self) -> bool:
        if self.transport == "tcp" and self.conn is None:
            self.listener.settimeout(0.05)
            try:
                self.conn, _ = self.listener.accept()
            except OSError:
                return False
        return True

    def _answer(self) -> None:
        while not self.stopped.is_set():
            if not self._connected():
                continue
            try:
                data = self._recv()
            except OSError:
                return
            if not data:
                return
            for command in self.parser.feed(data):
                reply, _ = self.firmware.execute(command)
                try:
                    with self.lock:
                        self._send(reply)
                except OSError:
                    return

    def _flood(self) -> None:
        self.flooding.wait()
        started = time.monotonic()
        while (not self.flood_stop.is_set() and self.flooded < self.limit
               and time.monotonic() - started < FLOOD_SECONDS):
            try:
                with self.lock:
                    self._send(self.junk)
            except OSError:
                return
            self.flooded += len(self.junk)
            if self.pause:
                self.flood_stop.wait(self.pause)
        self.flood_over.set()

    def close(self) -> None:
        self.stopped.set()
        self.flood_stop.set()
        self.flooding.set()
        if self.transport == "pty":
            os.close(self.master)
            os.close(self.slave)
        else:
            self.listener.close()
            if self.conn is not None:
                self.conn.close()
        for thread in self.threads:
            thread.join(timeout=FLOOD_SECONDS + 2)


@pytest.mark.parametrize("junk", ["random", "length bytes"])
@pytest.mark.parametrize("transport", ["pty", "tcp"])
@pytest.mark.parametrize("flood", ["steady", "continuous", "burst"])
@pytest.mark.parametrize("version", [1, 2])
def test_a_flood_never_holds_a_step_longer_than_its_timeout_plus_the_margin(transport, junk,
                                                                           flood, version):
    """steady: 800 kB/s for 3 s; continuous: a chunk every 2 ms for 3 s (the line never falls
    quiet for a poll); burst: 2 MB as fast as the line takes it."""
    options = {"steady": {}, "continuous": {"pause": 0.002, "limit": 10**9},
               "burst": {"pause": 0.0, "limit": 2_000_000}}[flood]
    robot = FloodingRobot(transport, _junk(junk), **options)
    try:
        with CrawlerRobot(robot.url, timeout=TIMEOUT, startup_timeout=1.0,
                          protocol=version) as env:
            assert env.label(env.reset()[0]) == "A3" and env.protocol_version == version
            robot.flooding.set()
            deadline = time.monotonic() + 2  # let junk pile up before the step
            while env.link._serial.in_waiting == 0 and time.monotonic() < deadline:
                time.sleep(0.01)
            started = time.monotonic()
            try:
                state, reward, *_ = env.step(Action.RIGHT)
            except RobotError:
                elapsed = time.monotonic() - started
            else:
                elapsed = time.monotonic() - started
                assert env.cell(state) == robot.firmware.cell  # a step that returned is true
            if flood != "burst":  # bounded by the driver, not by the flood's end
                assert not robot.flood_over.is_set()
            assert elapsed < TIMEOUT + STEP_MARGIN, f"held {elapsed:.2f} s"
    finally:
        robot.close()


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_after_a_flood_the_robot_is_found_where_it_is(transport):
    robot = FloodingRobot(transport, _junk("random"))
    try:
        with CrawlerRobot(robot.url, timeout=TIMEOUT, startup_timeout=1.0) as env:
            env.reset()
            robot.flooding.set()
            try:
                env.step(Action.RIGHT)
            except RobotError:
                pass
            robot.flood_stop.set()  # the flood ends once the driver has read what is queued
            for attempt in range(3):
                try:
                    state, _ = env.reset()
                    break
                except RobotError:
                    assert attempt < 2
            assert env.cell(state) == robot.firmware.cell
            _, reward, *_ = env.step(Action.DOWN if env.label(state) == "B3" else Action.RIGHT)
            assert reward in (20.0, 17.0)
    finally:
        robot.close()


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_a_flood_never_holds_a_state_query_past_its_bound(transport):
    """reset() after a failed step: a quiet-line wait (≤ 2 × timeout), then the reply (≤ timeout)."""
    from crawlerlib.robot.driver import POLL_INTERVAL

    robot = FloodingRobot(transport, _junk("random"), pause=0.002, limit=10**9)
    try:
        with CrawlerRobot(robot.url, timeout=TIMEOUT, startup_timeout=1.0, retries=0) as env:
            env.reset()
            robot.flooding.set()
            try:
                env.step(Action.RIGHT)
            except RobotError:
                pass
            started = time.monotonic()
            try:
                state, _ = env.reset()
            except RobotError:
                pass
            else:
                assert env.cell(state) == robot.firmware.cell
            elapsed = time.monotonic() - started
            assert not robot.flood_over.is_set()
            assert elapsed < 3 * TIMEOUT + 2 * POLL_INTERVAL + STEP_MARGIN, f"{elapsed:.2f} s"
    finally:
        robot.close()
