"""Build the reference firmware and run it in simavr with its harness (firmware/sim).

Used by the firmware tests and by ``firmware/sim/roundtrip.py``. Nothing here sleeps for a
fixed time: every wait polls a condition (the harness's state line) up to a deadline.
"""

from __future__ import annotations

import ctypes.util
import os
import queue
import shutil
import subprocess
import threading
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"

#: The tests' build: 10 ms servo frames, a move of 3 frames, no settling frame beyond the
#: one the firmware always waits (so a walk is 40 ms of firmware time, not 160 ms).
TEST_BUILD = {"FRAME_US": "10000", "MOVE_FRAMES": "3", "SETTLE_FRAMES": "0"}

#: What the firmware tests need; (what to look for, the Debian package that brings it).
REQUIREMENTS = [
    ("make", "make"),
    ("avr-gcc", "gcc-avr"),
    ("/usr/lib/avr/include/avr/io.h", "avr-libc"),
    ("gcc", "gcc"),
    ("/usr/include/simavr/sim_avr.h", "libsimavr-dev"),
    ("/usr/include/simavr/parts/uart_pty.h", "libsimavr-dev"),
    ("/usr/include/libelf.h", "libelf-dev"),
    ("lib:simavr", "libsimavr-dev"),
    ("lib:simavrparts", "libsimavrparts1"),
]


def missing_requirements() -> list[str]:
    """The Debian packages the firmware tests need that are not installed."""
    missing = []
    for thing, package in REQUIREMENTS:
        if thing.startswith("lib:"):
            found = ctypes.util.find_library(thing[4:])
        elif thing.startswith("/"):
            found = Path(thing).exists()
        else:
            found = shutil.which(thing)
        if not found and package not in missing:
            missing.append(package)
    return missing


def build(folder: Path, **settings: str) -> tuple[Path, Path, str]:
    """Build the firmware and the harness into ``folder``; return (elf, harness, output)."""
    options = [f"{key}={value}" for key, value in settings.items()]
    result = subprocess.run(["make", "-C", str(FIRMWARE), f"BUILD={folder}", *options, "all", "sim"],
                            capture_output=True, text=True)
    output = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"the firmware build failed:\n{output}")
    return folder / "crawler.elf", folder / "crawler_sim", output


def write_table(path: Path, rewards) -> np.ndarray:
    """Write a 5 × 5 × 4 reward table (ticks, rounded to whole numbers) for the harness."""
    ticks = np.rint(np.asarray(rewards, dtype=float).reshape(5, 5, 4)).astype(int)
    lines = ["crawler-reward-table 1", "5 5"]
    lines += [f"{r} {c} " + " ".join(str(v) for v in ticks[r, c]) for r in range(5) for c in range(5)]
    path.write_text("\n".join(lines) + "\n")
    return ticks


class Move(NamedTuple):
    """One move in the harness's log: from (row, col), the action, to (row, col), ticks sent."""

    before: tuple[int, int]
    action: int
    after: tuple[int, int]
    ticks: int


class State(NamedTuple):
    """The harness's ``state`` line: simulated time (µs), bytes received, pulse widths."""

    time_us: int
    rx_bytes: int
    last_rx_us: int
    pin9_us: float
    pin10_us: float
    moves: int


class SimulatedRobot:
    """The firmware running in simavr, its UART on a pty linked at ``link``.

    Args:
        elf, harness: from :func:`build`.
        folder: where the table, the link and the move log go (one folder per robot,
            so robots side by side never share a name).
        rewards: the body's ticks per (row, col, action).
        speed: the harness's ``--speed`` (simulated time ≤ speed × wall time).
        invert: the inversion switch is closed.
        eeprom: a file for the EEPROM (loaded at start if it exists, saved at the end).
        setup: the calibration the body starts with (x pin, min, max, y pin, min, max).
    """

    def __init__(self, elf: Path, harness: Path, folder: Path, rewards, *, speed: float = 2.0,
                 invert: bool = False, eeprom: Path | None = None,
                 setup: tuple[int, ...] | None = None, timeout: float = 10.0) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.table = write_table(folder / "table.txt", rewards)
        self.link = str(folder / "robot")
        self.log_path = folder / "moves.log"
        self.timeout = timeout
        command = [str(harness), str(elf), "--table", str(folder / "table.txt"), "--link", self.link,
                   "--log", str(self.log_path), "--speed", str(speed)]
        if invert:
            command.append("--invert")
        if eeprom is not None:
            command += ["--eeprom", str(eeprom)]
        if setup is not None:
            command += ["--setup", *map(str, setup)]
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, bufsize=1)
        self._lines: queue.Queue[str] = queue.Queue()
        self.errors: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(self.process.stdout, self._lines),
                                          daemon=True),
                         threading.Thread(target=self._read_errors, daemon=True)]
        for reader in self._readers:
            reader.start()
        try:
            self._expect("ready")
        except BaseException:
            self.close()
            raise

    def _read(self, stream, lines) -> None:
        for line in stream:
            if not line.startswith("move "):  # moves are read from the log file
                lines.put(line.strip())

    def _read_errors(self) -> None:
        for line in self.process.stderr:
            self.errors.append(line.strip())

    def _expect(self, prefix: str) -> str:
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or self.process.poll() is not None:
                raise RuntimeError(f"the harness did not print {prefix!r} (exit code "
                                   f"{self.process.poll()}, stderr: {self.errors})")
            try:
                line = self._lines.get(timeout=min(left, 0.5))
            except queue.Empty:
                continue
            if line.startswith(prefix):
                return line

    def _send(self, line: str) -> None:
        self.process.stdin.write(line + "\n")
        self.process.stdin.flush()

    def state(self) -> State:
        """Ask the harness for its state (simulated time, bytes in, pulse widths, moves)."""
        self._send("state")
        fields = self._expect("state ").split()[1:]
        return State(int(fields[0]), int(fields[1]), int(fields[2]), float(fields[3]),
                     float(fields[4]), int(fields[5]))

    def wait_until(self, condition, what: str) -> State:
        """Poll the state until ``condition(state)`` holds (or fail after ``timeout``)."""
        deadline = time.monotonic() + self.timeout
        while True:
            state = self.state()
            if condition(state):
                return state
            if time.monotonic() > deadline:
                raise AssertionError(f"the simulated robot never got to {what}: {state}")

    def wait_quiet(self, rx_bytes: int, quiet_us: int) -> State:
        """Wait until ``rx_bytes`` bytes have reached the firmware and then ``quiet_us`` passed."""
        return self.wait_until(lambda s: s.rx_bytes >= rx_bytes and s.time_us - s.last_rx_us > quiet_us,
                               f"{rx_bytes} bytes received and {quiet_us} µs of quiet")

    def setup(self, x_pin: int, x_min: int, x_max: int, y_pin: int, y_min: int, y_max: int) -> None:
        """Tell the body the calibration the firmware was given (to read its pulses right)."""
        self._send(f"setup {x_pin} {x_min} {x_max} {y_pin} {y_min} {y_max}")
        self._expect("setup ok")

    def moves(self) -> list[Move]:
        """The harness's own log of the moves, oldest first."""
        if not self.log_path.exists():
            return []
        moves = []
        for line in self.log_path.read_text().splitlines():
            r0, c0, action, r1, c1, ticks = map(int, line.split())
            moves.append(Move((r0, c0), action, (r1, c1), ticks))
        return moves

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self._send("quit")
                self.process.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.process.kill()
                self.process.wait()
        for reader in self._readers:  # they stop at the end of the harness's output
            reader.join(timeout=5)
        for stream in (self.process.stdin, self.process.stdout, self.process.stderr):
            stream.close()
        if os.path.lexists(self.link):
            os.unlink(self.link)
