"""The virtual robot's firmware as logic with a clock: bytes in, bytes out, no threads.

:class:`Firmware` is the robot's behaviour, one request at a time (move a
joint, report the state, answer a hello or a NAK). :class:`RobotCore` adds what
happens on a serial line over time: the servos' move time, a torn frame
forgotten after ``frame_timeout``, a boot time, and the faults a test injects.
Every transport serves the same core: a pseudo-terminal and a TCP port
(threads in :mod:`crawlerlib.robot.virtual`) and the in-process ``crawler://``
URL (:mod:`crawlerlib.robot.urlhandler`), so they cannot disagree about a byte.
"""

from __future__ import annotations

import bisect
import itertools
import threading
import time
from collections import deque
from dataclasses import dataclass

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.robot import protocol
from crawlerlib.robot.protocol import BadFrame, Command, FrameParser, Hello

FAULTS = ("drop", "corrupt", "delay", "garbage", "torn", "disconnect", "late")
#: How many log entries a robot keeps by default (the newest).
LOG_SIZE = 10_000
#: Put in the output queue where the line drops (a "disconnect" fault).
DROP = None


@dataclass
class LogEntry:
    """What the virtual robot did for one command (its own record, to check a driver against)."""

    time: float
    command: str
    action: int | None
    before: tuple[int, int]
    after: tuple[int, int]
    reward: int
    fault: str | None = None


@dataclass
class Fault:
    """A fault waiting for the next reply to ``command`` (``None``: to any command)."""

    kind: str
    count: int = 1
    command: int | None = None
    byte: int = 2
    value: int | None = None
    seconds: float = 0.5
    data: bytes = b"\x55\xaa\x03\x07\xfe\x00\x13"
    keep: int = 2
    before_move: bool = False
    fix_crc: bool = False

    def matches(self, kind: int) -> bool:
        return self.command is None or self.command == kind

    def damage(self, reply: bytes, previous: bytes) -> bytes:
        """The bytes sent instead of ``reply`` (``previous``: the reply sent before it).

        ``delay``, ``drop`` and ``disconnect`` are timing and transport matters
        for the server; here they send the reply unchanged (or nothing).
        """
        if self.kind == "drop" or self.kind == "disconnect":
            return b""
        if self.kind == "corrupt":
            damaged = bytearray(reply)
            if self.byte < len(damaged):
                damaged[self.byte] = damaged[self.byte] ^ 1 if self.value is None else self.value
            if self.fix_crc and damaged and damaged[0] == protocol.V2_SYNC:
                damaged[-1] = protocol.crc8(bytes(damaged[1:-1]))
            return bytes(damaged)
        if self.kind == "garbage":
            return self.data + reply
        if self.kind == "torn":
            return reply[:self.keep]
        if self.kind == "late":
            return previous + reply
        return reply


class Firmware:
    """The robot's firmware as pure logic: a command in, the reply bytes out.

    Args:
        world: the body: a grid environment with ``rows``, ``cols``, ``valid``,
            ``state``, ``reset`` and ``step`` (CrawlerSim, GridWorld, ...). Its
            rewards (noise included) are the encoder's ticks, rounded to whole
            ticks and clipped to a signed byte as a firmware sends them.
        start: the joints' position at power-on (default: the world's start cell).
        seed: seed for the world's noise.
        invert_encoder: the paper's DIP switch: the encoder's ticks are negated
            (the robot learns to walk backward).
        surface_change_at: after this many walks the ground changes to grass
            (``None``: never), as in the paper's lab (tar → grass) during a run.
    """

    def __init__(self, world, *, start: object = None, seed: int | None = None,
                 invert_encoder: bool = False, surface_change_at: int | None = None) -> None:
        self.world = world
        if world.rows > 255 or world.cols > 255:
            raise ValueError(f"a robot's grid must fit the protocol's bytes (at most 255 × 255), "
                             f"got {world.rows} × {world.cols}")
        if surface_change_at is not None:
            surface_change_at = check_int("surface_change_at", surface_change_at, 0)
        world.reset(seed=seed, options=None if start is None else {"start": start})
        self.invert_encoder = bool(invert_encoder)
        self.surface_change_at = surface_change_at
        self.walks = 0
        self.servos: tuple[int, ...] | None = None
        self._changes()

    def _changes(self) -> None:
        if self.surface_change_at is not None and self.walks == self.surface_change_at:
            self.world = on_grass(self.world)

    @property
    def cell(self) -> tuple[int, int]:
        """The joints' position ``(row, col)``."""
        return divmod(int(self.world.state), self.world.cols)

    def execute(self, command: Command | Hello | BadFrame) -> tuple[bytes, LogEntry | None]:
        """Carry out one request; return the reply frame (in the request's framing) and a log entry.

        A HELLO is answered with the version the robot speaks (no log entry); a
        damaged or unknown v2 frame with a NAK; an impossible move or an action
        byte above 3 moves nothing: v1 replies with the unchanged position and
        reward 0, v2 with NAK 0x04.
        """
        if isinstance(command, Hello):
            if command.version < 1:
                return b"", None
            return protocol.hello_frame(min(command.version, protocol.HIGHEST_VERSION)), None
        before = self.cell
        if isinstance(command, BadFrame):
            entry = LogEntry(time.monotonic(), f"NAK {protocol.NAK_MEANINGS[command.code]}", None,
                             before, before, 0)
            return protocol.nak_frame(command.seq, command.code), entry
        reward = 0
        action = None
        possible = True
        if command.type == protocol.WALK_AND_RETURN:
            action = command.action
            possible = action < 4 and bool(self.world.valid[self.world.state, action])
            if possible:
                ticks = self.world.step(action)[1]
                reward = protocol.clamp_reward(-ticks if self.invert_encoder else ticks)
                self.walks += 1
                self._changes()
        elif command.type == protocol.SET_SERVO_POSITION:
            self.servos = command.servos
        row, col = self.cell
        entry = LogEntry(time.monotonic(), command.name, action, before, (row, col), reward)
        if command.version == 1:
            return protocol.reply_frame(command.type, col, row, reward), entry
        if not possible:
            return protocol.nak_frame(command.seq, protocol.NAK_IMPOSSIBLE_MOVE), entry
        return protocol.v2_reply_frame(command.seq, command.type, col, row, reward), entry


def grass_rewards(rows: int, cols: int):
    """The default simulator's expected table on grass: what a recorded robot turns into."""
    from crawlerlib.worlds.crawler import CrawlerSim

    return CrawlerSim(rows, cols, surface="grass").to_gridworld().rewards


def on_grass(world):
    """The same body on grass: a world with a ground (``set_surface``) changes it; a plain
    reward table becomes the default simulator's table on grass, with the same reward
    noise and random generator, the joints where they were."""
    if callable(getattr(world, "set_surface", None)):
        world.set_surface("grass")
        return world
    from crawlerlib.worlds.gridworld import GridWorld

    grass = GridWorld(world.rows, world.cols, grass_rewards(world.rows, world.cols),
                      max_steps=None, reward_noise=getattr(world, "reward_noise", 0.0))
    grass.np_random = world.np_random
    grass.state = world.state
    return grass


class RobotLog(list):
    """The robot's log: a list of :class:`LogEntry` that keeps only the newest ``maxlen``.

    A virtual robot serving a class all day must not grow without bound;
    ``dropped`` counts the entries let go.
    """

    def __init__(self, maxlen: int = LOG_SIZE) -> None:
        super().__init__()
        self.maxlen = check_int("log_size", maxlen, 1)
        self.dropped = 0

    def append(self, entry: LogEntry) -> None:
        super().append(entry)
        if len(self) > self.maxlen:
            del self[0]
            self.dropped += 1


class RobotCore:
    """A firmware on a serial line, driven by a clock: :meth:`feed` bytes in, :meth:`pull` bytes out.

    Requests are carried out one at a time, as a firmware does: a walk keeps
    the robot busy for ``move_time`` and its reply leaves at the end of the
    move; a request that arrives meanwhile waits. Times are ``time.monotonic()``
    unless given.

    Args:
        firmware: the robot's behaviour (:class:`Firmware`).
        move_time: seconds a walk takes.
        frame_timeout: seconds after its last byte that a half-received request is forgotten.
        boot_time: seconds after :meth:`boot` during which received bytes are ignored.
        banner: bytes sent once the boot is over.
        v1_only: speak only protocol v1.
        log_size: how many log entries to keep.
    """

    def __init__(self, firmware: Firmware, *, move_time: float = 0.1, frame_timeout: float = 0.1,
                 boot_time: float = 0.0, banner: bytes = b"", v1_only: bool = False,
                 log_size: int = LOG_SIZE) -> None:
        self.firmware = firmware
        self.move_time = check_number("move_time", move_time, 0, 60)
        self.frame_timeout = check_number("frame_timeout", frame_timeout, 0, 60, low_open=True)
        self.boot_time = check_number("boot_time", boot_time, 0, 60)
        self.banner = bytes(banner)
        self.parser = FrameParser(v1_only=v1_only)
        self.log = RobotLog(log_size)
        self.ignored_bytes = 0
        self.lock = threading.RLock()
        self._faults: list[Fault] = []
        self._pending: deque[tuple[float, object]] = deque()
        self._out: list[tuple[float, int, bytes | None]] = []
        self._order = itertools.count()
        self._busy_until = 0.0
        self._last_rx: float | None = None
        self._previous_reply = b""
        self._port = None
        self.on_attach = None
        self.boot()

    # --- the in-process line (crawler://) ---------------------------------------------------

    def attach(self, port) -> bool:
        """Connect ``port`` (one at a time, like a serial device opened exclusively).

        Returns False if another port is attached. The firmware boots, as an
        Arduino does when its port opens.
        """
        with self.lock:
            if self._port is not None and self._port is not port:
                return False
            self._port = port
            self.boot()
        if self.on_attach is not None:
            self.on_attach()
        return True

    def detach(self, port) -> None:
        """``port`` closed or lost its line."""
        with self.lock:
            if self._port is port:
                self._port = None
                self.line_dropped()

    def detach_all(self) -> None:
        with self.lock:
            self._port = None
            self.line_dropped()

    # --- the line ---------------------------------------------------------------------------

    def boot(self, now: float | None = None) -> None:
        """Restart: forget everything received, ignore bytes for ``boot_time``, then the banner."""
        now = time.monotonic() if now is None else now
        with self.lock:
            self._booted_at = now + self.boot_time
            self._banner_due = bool(self.banner)
            self.parser.discard_partial()
            self._pending.clear()
            self._out.clear()
            self._busy_until = now

    def line_dropped(self) -> None:
        """The connection is gone: what was queued on it is lost (the robot stays where it is)."""
        with self.lock:
            self.parser.discard_partial()
            self._pending.clear()
            self._out.clear()

    def feed(self, data: bytes, now: float | None = None) -> None:
        """Bytes received from the host."""
        now = time.monotonic() if now is None else now
        with self.lock:
            self._advance(now)
            if now < self._booted_at:
                self.ignored_bytes += len(data)
                return
            self._pending.extend((now, request) for request in self.parser.feed(bytes(data)))
            self._last_rx = now
            self._advance(now)

    def pull(self, now: float | None = None) -> tuple[bytes, bool]:
        """The bytes due on the line by ``now``, and whether the line drops after them."""
        now = time.monotonic() if now is None else now
        with self.lock:
            self._advance(now)
            out = bytearray()
            while self._out and self._out[0][0] <= now:
                _, _, data = self._out.pop(0)
                if data is DROP:
                    self.line_dropped()
                    return bytes(out), True
                out += data
            return bytes(out), False

    def next_event(self, now: float | None = None) -> float | None:
        """When something will next happen on its own (a reply due, a torn frame dropped)."""
        now = time.monotonic() if now is None else now
        with self.lock:
            times = []
            if self._out:
                times.append(self._out[0][0])
            if self._pending:
                times.append(self._busy_until)
            if self.parser.buffer and self._last_rx is not None:
                times.append(self._last_rx + self.frame_timeout)
            if self._banner_due:
                times.append(self._booted_at)
            return min(times) if times else None

    def send_raw(self, data: bytes, now: float | None = None) -> None:
        """Put bytes on the line now, unasked (noise, a boot message)."""
        now = time.monotonic() if now is None else now
        with self.lock:
            self._queue(now, bytes(data))

    # --- faults -----------------------------------------------------------------------------

    def inject(self, kind: str, *, count: int = 1, command: int | None = None, **options) -> Fault:
        """Make the next ``count`` replies (to ``command``, default any) go wrong (see VirtualRobot)."""
        check_choice("kind", kind, FAULTS)
        allowed = ("byte", "value", "seconds", "data", "keep", "before_move", "fix_crc")
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError(f"unknown fault option(s) {', '.join(unknown)}; "
                             f"the options are {', '.join(allowed)}")
        fault = Fault(kind, check_int("count", count, 1), command, **options)
        check_int("byte", fault.byte, 0, protocol.V2_REPLY_SIZE - 1)
        if fault.value is not None:
            check_int("value", fault.value, 0, 255)
        check_number("seconds", fault.seconds, 0, 60)
        check_int("keep", fault.keep, 0, protocol.V2_REPLY_SIZE - 1)
        with self.lock:
            self._faults.append(fault)
        return fault

    def clear_faults(self) -> None:
        with self.lock:
            self._faults.clear()

    def _take_fault(self, kind: int) -> Fault | None:
        for fault in self._faults:
            if fault.matches(kind):
                fault.count -= 1
                if fault.count == 0:
                    self._faults.remove(fault)
                return fault
        return None

    # --- the firmware's loop ----------------------------------------------------------------

    def _queue(self, due: float, data: bytes | None) -> None:
        if data is DROP or data:
            bisect.insort(self._out, (due, next(self._order), data), key=lambda item: item[:2])

    def _advance(self, now: float) -> None:
        if (self.parser.buffer and self._last_rx is not None
                and now - self._last_rx > self.frame_timeout):
            self.parser.discard_partial()  # a torn frame
        if self._banner_due and now >= self._booted_at:
            self._banner_due = False
            self._queue(self._booted_at, self.banner)
        while self._pending and self._busy_until <= now:
            arrived, request = self._pending.popleft()
            self._carry_out(request, max(arrived, self._busy_until))

    def _carry_out(self, request, start: float) -> None:
        fault = self._take_fault(request.type) if isinstance(request, Command) else None
        if fault is not None and fault.kind == "disconnect" and fault.before_move:
            cell = self.firmware.cell
            self.log.append(LogEntry(start, request.name, None, cell, cell, 0, "disconnect"))
            self._queue(start, DROP)
            self._busy_until = start
            return
        reply, entry = self.firmware.execute(request)
        walking = isinstance(request, Command) and request.type == protocol.WALK_AND_RETURN
        due = start + (self.move_time if walking else 0.0)
        if fault is not None and fault.kind == "delay":
            due += fault.seconds
        self._busy_until = due
        if entry is not None:
            entry.time = start
            entry.fault = None if fault is None else fault.kind
            self.log.append(entry)
        previous, self._previous_reply = self._previous_reply, reply
        if fault is not None and fault.kind == "disconnect":
            self._queue(due, DROP)
        else:
            self._queue(due, reply if fault is None else fault.damage(reply, previous))
