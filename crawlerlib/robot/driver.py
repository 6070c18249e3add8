"""The serial link to a crawler robot: send a command, get a checked reply, or a clear error.

:class:`RobotLink` is the transport under :class:`~crawlerlib.robot.environment.CrawlerRobot`.
It opens the port once (``serial_for_url``: a device, ``socket://``,
``rfc2217://``, ``loop://`` or the in-process ``crawler://``), optionally
negotiates protocol v2 (``protocol=2`` or ``"auto"``: sequence numbers and a
CRC-8, see docs/protocol.md), and then, for every command:

1. throws away stale bytes still waiting on the line (a late reply, noise),
   for at most one poll;
2. writes the frame and reads the reply until a deadline (``timeout``);
3. checks it: in v1 length and ranges (:func:`~crawlerlib.robot.protocol.find_reply`
   resynchronises after garbage), in v2 the seq and the CRC
   (:func:`~crawlerlib.robot.protocol.find_v2_reply`).

It never returns a state the robot is not in, or a reward it did not send.
A walk reply that comes alone on the line for the expected cell (or the cell
the robot stood on) is taken as sent; any other is confirmed by asking the
robot for its state, and one that cannot be trusted (found among garbage for a
cell the move cannot reach, or rejected in v2) raises :class:`ProtocolError`.
Only the state query is retried, because asking twice does no harm; a walk is
never repeated, since the robot may already have moved. After a fault the
next state query first waits for the line to fall quiet, so a late reply is
never mistaken for the answer to a new question.

Every read loop has a deadline: under any input a step returns or raises
within ``timeout + STEP_MARGIN``. The link keeps a log of the bytes it sent and
received (``log``) and counters (``stats``), which the tests and a curious
student can inspect.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, fields
from typing import NamedTuple

try:
    import serial
except ImportError:  # pragma: no cover - pyserial is in the project's dependencies
    raise ImportError("the robot driver needs pyserial: pip install pyserial") from None

from crawlerlib._validate import check_int, check_number
from crawlerlib.robot import protocol as wire
from crawlerlib.robot.errors import (
    CommandRefused,
    PortError,
    ProtocolError,
    RobotDisconnected,
    RobotError,
    RobotTimeout,
)
from crawlerlib.robot.ports import open_port
from crawlerlib.robot.protocol import REPLY_SIZE, Nak, Reply

#: The longest a single read blocks: short, so every read loop sees its deadline in time.
POLL_INTERVAL = 0.05
#: How far past its ``timeout`` a step (a walk with its confirmation) may return or raise,
#: under any input: one read poll, plus time for a busy computer to schedule the driver.
STEP_MARGIN = 0.25
#: How long the line must be silent before a confirming state query inside a step.
QUIET_GAP = POLL_INTERVAL
#: What ``protocol=`` accepts.
PROTOCOLS = (1, 2, "auto")
#: The most bytes read at once (a flood is read in pieces this big, each checked).
READ_CHUNK = 4096


class LogRecord(NamedTuple):
    """One entry of the link's log: ``direction`` is ``"tx"``, ``"rx"`` or ``"junk"``."""

    time: float
    direction: str
    data: bytes


@dataclass
class LinkStats:
    """Counters of what went over the line and what went wrong."""

    commands: int = 0
    replies: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    retries: int = 0
    timeouts: int = 0
    protocol_errors: int = 0
    resyncs: int = 0
    junk_bytes: int = 0
    confirmations: int = 0
    rejected_frames: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class RobotLink:
    """An open serial connection to a crawler robot that speaks the Teachingbox protocol.

    Args:
        port: ``"/dev/ttyUSB0"``, ``"COM3"``, ``"socket://host:port"``,
            ``"rfc2217://host:port"`` or ``"loop://"``.
        baudrate: the line speed (the paper's robot and its radio: 19,200).
        rows, cols: the robot's grid; replies off the grid are rejected.
        timeout: seconds to wait for one reply before :class:`RobotTimeout`.
        retries: how often a state query is repeated after a timeout or a bad reply.
        startup_timeout: seconds to wait for the robot's first answer after the
            port opens (an Arduino restarts when its port opens); 0 skips the check.
        strict: demand that a reply's type byte echoes the command's (the
            original driver accepted any).
        log_size: how many log records to keep.
        protocol: ``1`` (the Teachingbox's protocol, the default), ``2`` (sequence
            numbers and CRC-8; the robot must answer the hello) or ``"auto"``
            (v2 if the robot answers the hello, else v1). See docs/protocol.md.
        hello_timeout: seconds to wait for the robot's answer to the hello.

    Attributes:
        protocol_version: 1 or 2, what the link speaks after connecting.

    Raises:
        PortError: the port could not be opened (the message says why).
        RobotTimeout: no answer within ``startup_timeout``.
        RobotError: ``protocol=2`` and the robot did not answer the hello.
    """

    def __init__(self, port: str, baudrate: int = wire.BAUDRATE, *, rows: int = 5,
                 cols: int = 5, timeout: float = 1.0, retries: int = 2,
                 startup_timeout: float = 3.0, strict: bool = False,
                 log_size: int = 1000, protocol: int | str = 1,
                 hello_timeout: float = 0.3) -> None:
        if protocol not in PROTOCOLS or type(protocol) not in (int, str):
            raise ValueError(f"protocol must be 1 (the Teachingbox's), 2 (with sequence numbers "
                             f"and checksums) or 'auto' (2 if the robot speaks it), got "
                             f"{protocol!r}")
        self.protocol = protocol
        self.hello_timeout = check_number("hello_timeout", hello_timeout, 0, 60, low_open=True)
        self.protocol_version = 1
        self.port = port
        self.baudrate = check_int("baudrate", baudrate, 50, 10_000_000)
        self.rows = check_int("rows", rows, 1, 255)
        self.cols = check_int("cols", cols, 1, 255)
        self.timeout = check_number("timeout", timeout, 0, 600, low_open=True)
        self.retries = check_int("retries", retries, 0, 100)
        self.startup_timeout = check_number("startup_timeout", startup_timeout, 0, 600)
        self.strict = bool(strict)
        self.log: deque[LogRecord] = deque(maxlen=check_int("log_size", log_size, 0))
        self.stats = LinkStats()
        self.first_reply: Reply | None = None
        self._lock = threading.RLock()
        self._serial = None
        self._open()

    # --- opening and closing --------------------------------------------------------------

    def _open(self) -> None:
        self._serial = open_port(self.port, self.baudrate, timeout=min(self.timeout, POLL_INTERVAL),
                                 write_timeout=self.timeout)
        self._lost: str | None = None
        self._dirty = False
        self._recent = b""  # the last bytes received, to recognise a busy robot's notice
        self.protocol_version = 1
        self._seq = 0
        self._expect_seq = 0
        try:
            if self.startup_timeout > 0:
                self.first_reply = self.wait_until_ready(self.startup_timeout)
            if self.protocol != 1:
                self._negotiate()
        except BaseException:
            self.close()  # a robot that does not answer must not keep the port locked
            raise

    def _negotiate(self) -> None:
        """Offer v2 with a hello; speak v2 if the robot answers ``30 01 02``, else stay on v1.

        A v1 robot discards the hello's bytes. On silence or any other answer
        the link waits for a quiet line, throws away what came, and keeps v1
        (or, with ``protocol=2``, raises :class:`RobotError`).
        """
        with self._lock:
            answer = wire.hello_frame(wire.HIGHEST_VERSION)
            deadline = time.monotonic() + self.hello_timeout
            self._prepare(deadline)
            self._write(answer)
            got = bytearray()
            last = time.monotonic()
            while len(got) < len(answer) and time.monotonic() < deadline:
                chunk = self._io(self._serial.read, len(answer) - len(got))
                if chunk:
                    got += chunk
                    last = time.monotonic()
            if got == answer and not self._waiting():
                self._record("rx", bytes(got))
                self.protocol_version, self._seq = 2, 0
                return
            self._junk(bytes(got))
            self._wait_quiet(self.hello_timeout, time.monotonic() + 2 * self.hello_timeout,
                             quiet_since=last)
            if self.protocol == 2:
                heard = f"it answered {bytes(got).hex(' ')}" if got else "it did not answer"
                raise RobotError(
                    f"The robot on {self.port} does not speak protocol v2: {heard} to the hello "
                    f"({answer.hex(' ')}) within {self.hello_timeout:g} s. Use protocol=1 (the "
                    f"Teachingbox's) or protocol='auto', or update its firmware.")

    def reconnect(self) -> Reply | None:
        """Close and open the port again (after a :class:`RobotDisconnected`); returns the state."""
        with self._lock:
            self.close()
            self._open()
            return self.first_reply

    def close(self) -> None:
        """Close the port (safe to call twice)."""
        with self._lock:
            if self._serial is not None:
                try:
                    self._serial.close()
                except Exception:  # closing a broken port must not hide why it broke
                    pass
                self._serial = None

    @property
    def closed(self) -> bool:
        return self._serial is None

    def __enter__(self) -> RobotLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else ("disconnected" if self._lost else "open")
        return f"RobotLink({self.port!r}, baudrate={self.baudrate}, {state})"

    # --- the commands ---------------------------------------------------------------------

    def wait_until_ready(self, seconds: float) -> Reply:
        """Ask for the state until the robot answers: for ``seconds``, plus one ``timeout``."""
        deadline = time.monotonic() + seconds
        while True:
            try:
                with self._lock:
                    return self._state_attempt(deadline + self.timeout, quiet_for=self.timeout,
                                               timeout=self.timeout)
            except (RobotTimeout, ProtocolError) as error:
                if time.monotonic() >= deadline:
                    raise RobotTimeout(
                        f"The robot on {self.port} did not answer within {seconds:g} s after the "
                        f"port was opened ({error}). Is it switched on, and is the baud rate "
                        f"{self.baudrate} right? An Arduino restarts when its port opens and "
                        f"needs a second or two before it listens: give it more time with "
                        f"startup_timeout=5.") from None

    def query_state(self, *, timeout: float | None = None, retries: int | None = None) -> Reply:
        """``GET_CURRENT_STATE``: where the joints are now. Retried, since asking twice is harmless.

        Only a clean reply counts (nothing but the reply on the line): a reply
        found among garbage may be a shifted or forged frame, so it is asked
        again rather than believed, even if two such replies agree.

        Each attempt waits at most ``timeout`` for the reply; after a fault it
        first waits for the line to fall quiet (at most ``2 × timeout``), so
        the whole call ends within ``retries + 1`` attempts of ``3 × timeout``
        plus two read polls (:data:`POLL_INTERVAL`) each.
        """
        retries = self.retries if retries is None else retries
        timeout = self.timeout if timeout is None else timeout
        with self._lock:
            error: RobotError | None = None
            for attempt in range(retries + 1):
                if attempt:
                    self.stats.retries += 1
                try:
                    return self._state_attempt(None, quiet_for=timeout, timeout=timeout)
                except (RobotTimeout, ProtocolError) as failure:
                    error = failure
            raise error

    def walk(self, action: int, expected: tuple[int, int] | None = None,
             start: tuple[int, int] | None = None) -> Reply:
        """``WALK_AND_RETURN``: move one joint; returns the robot's new position and reward.

        Args:
            action: ``Action.UP=0, DOWN=1, LEFT=2, RIGHT=3``.
            expected: the ``(row, col)`` the move should reach.
            start: the ``(row, col)`` the robot stood on (a stalled servo stays there).

        The driver never returns a state the robot is not in, or a reward it did
        not send. A clean reply (nothing else on the line) for ``expected`` or
        ``start`` is taken as sent. Any other reply is confirmed with a clean
        state query: a clean reply for another cell that the robot confirms is
        the truth (a joint pushed by hand); a reply found among garbage for
        another cell cannot be trusted (it may be a shifted frame, its reward
        made up) and raises :class:`ProtocolError`, as does a failed confirmation.

        The whole walk, confirmation included, returns or raises within
        ``timeout + STEP_MARGIN``, whatever arrives on the line. It is never
        repeated on failure (the robot may have moved), and it refuses to start
        after a failed command: :meth:`query_state` first finds the robot.
        """
        frame = wire.walk_frame(action)
        plausible = {tuple(c) for c in (expected, start) if c is not None}
        with self._lock:
            deadline = time.monotonic() + self.timeout
            if self._dirty and self._serial is not None and not self._lost:
                raise RobotError(
                    f"The last command on {self.port} failed, so the robot's position is not "
                    f"known and a late reply may still arrive: ask where it is first "
                    f"(reset(), or link.query_state()).")
            try:
                reply, clean = self._exchange(frame, wire.WALK_AND_RETURN, deadline)
            except CommandRefused:
                raise  # the robot did not move: where it is is known
            except ProtocolError as error:
                if self.protocol_version == 2 and time.monotonic() < deadline:
                    raise self._with_state(error, deadline) from None
                raise
            if clean and (expected is None or reply.cell in plausible):
                return reply
            self._dirty = self._dirty or not clean
            self.stats.confirmations += 1
            try:
                check = self._confirm(deadline)
            except RobotError as error:
                self.stats.protocol_errors += 1
                raise ProtocolError(
                    f"The reply to WALK_AND_RETURN (x={reply.x}, y={reply.y}, reward "
                    f"{reply.reward}) needed confirming, but asking the robot where it is "
                    f"failed ({error}). The step is lost; reset() asks the robot again."
                ) from None
            if check.cell != reply.cell:
                self.stats.protocol_errors += 1
                raise ProtocolError(
                    f"The reply to WALK_AND_RETURN said x={reply.x}, y={reply.y}, but the robot "
                    f"then reported x={check.x}, y={check.y}: the reply was damaged on the way, "
                    f"so its reward cannot be trusted either. The step is lost; reset() asks the "
                    f"robot where it is.")
            if not clean and expected is not None and reply.cell not in plausible:
                self.stats.protocol_errors += 1
                raise ProtocolError(
                    f"The reply to WALK_AND_RETURN came with garbage around it and names a cell "
                    f"(x={reply.x}, y={reply.y}) the move cannot reach: it may be a shifted or "
                    f"forged frame, so its reward cannot be trusted. The robot is at x={check.x}, "
                    f"y={check.y}; the step is lost.")
            return reply

    def set_servo_position(self, x_id: int, x_min: int, x_max: int, y_id: int, y_min: int,
                           y_max: int, *, wait_reply: bool = True) -> Reply | None:
        """``SET_SERVO_POSITION``: which servos drive x and y and their ranges (sent as given).

        The paper's robot used servo ids 2 and 6 with positions 100–116. Our
        virtual robot answers with a state reply; ``wait_reply=False`` is for a
        firmware that does not.
        """
        frame = wire.servo_frame(x_id, x_min, x_max, y_id, y_min, y_max)
        with self._lock:
            deadline = time.monotonic() + self.timeout
            if wait_reply:
                return self._exchange(frame, wire.SET_SERVO_POSITION, deadline)[0]
            self._prepare(deadline)
            self._request(frame)
            return None

    # --- state queries --------------------------------------------------------------------

    def _state_attempt(self, deadline: float | None, *, quiet_for: float,
                       timeout: float | None = None) -> Reply:
        """One state query: a clean reply, or :class:`RobotTimeout` / :class:`ProtocolError`.

        After a fault it first waits for a quiet line (``quiet_for``, at most
        twice that); then it waits ``timeout`` for the reply. Nothing goes past
        ``deadline`` (``None``: no overall limit).
        """
        end = float("inf") if deadline is None else deadline
        self._prepare(end, quiet_for=quiet_for)
        reply_deadline = end if timeout is None else min(end, time.monotonic() + timeout)
        self._request(wire.state_frame())
        try:
            reply, clean = self._read_reply(wire.GET_CURRENT_STATE, reply_deadline)
        except CommandRefused:
            raise  # a complete answer: nothing late can follow it
        except (RobotTimeout, ProtocolError):
            self._dirty = True
            raise
        if clean:
            return reply
        self._dirty = True
        self.stats.protocol_errors += 1
        raise ProtocolError(
            f"The robot's answer to GET_CURRENT_STATE on {self.port} came with garbage around it, "
            f"so it cannot be trusted. Check the cable or radio link, the baud rate and the "
            f"firmware (does it send anything besides the replies?).")

    def _with_state(self, error: ProtocolError, deadline: float) -> ProtocolError:
        """``error`` with where the robot is now (v2: the walk's reply could not be trusted)."""
        try:
            check = self._confirm(deadline)
        except RobotError:
            return error
        where = ProtocolError(f"{error} The step is lost; the robot is at x={check.x}, "
                              f"y={check.y}.")
        where.state = check
        return where

    def _confirm(self, deadline: float) -> Reply:
        """A clean state reply before ``deadline`` (the walk's own), asking as often as time allows."""
        error: RobotError | None = None
        while time.monotonic() < deadline:
            if error is not None:
                self.stats.retries += 1
            try:
                return self._state_attempt(deadline, quiet_for=QUIET_GAP)
            except (RobotTimeout, ProtocolError) as failure:
                error = failure
        raise error or RobotTimeout(f"no time was left within timeout={self.timeout:g} s")

    # --- one exchange ---------------------------------------------------------------------

    def _exchange(self, frame: bytes, kind: int, deadline: float) -> tuple[Reply, bool]:
        """Send ``frame`` and read its reply; ``clean`` is False if garbage came with it."""
        self._prepare(deadline, quiet_for=self.timeout)
        self._request(frame)
        try:
            return self._read_reply(kind, deadline)
        except CommandRefused:
            raise  # a complete answer: nothing late can follow it
        except (RobotTimeout, ProtocolError):
            self._dirty = True
            raise

    def _prepare(self, deadline: float, *, quiet_for: float | None = None) -> None:
        """Make sure the port is usable and nothing old waits on the line.

        After a fault, wait until the line has been quiet for ``quiet_for``, for
        at most twice that (and never past ``deadline``): a reply that was
        merely late arrives now and is not taken for the next answer. Otherwise
        throw away what waits, for at most one poll: a line that keeps sending
        is noise, and the next reply's checks still apply.
        """
        if self._serial is None:
            raise RobotDisconnected(f"the port {self.port} is closed; open a new connection")
        if self._lost:
            raise RobotDisconnected(self._lost)
        now = time.monotonic()
        if self._dirty:
            quiet_for = self.timeout if quiet_for is None else quiet_for
            self._wait_quiet(quiet_for, min(deadline, now + 2 * quiet_for))
            self._dirty = False
            return
        until = min(deadline, now + POLL_INTERVAL)
        while time.monotonic() < until:
            waiting = self._waiting()
            if not waiting:
                return
            # in_waiting counts bytes on a device but is only 0 or 1 on a socket.
            self._junk(self._io(self._serial.read, waiting if waiting > 1 else READ_CHUNK))

    def _wait_quiet(self, quiet_for: float, until: float, *,
                    quiet_since: float | None = None) -> None:
        quiet_since = time.monotonic() if quiet_since is None else quiet_since
        while True:
            now = time.monotonic()
            if now - quiet_since >= quiet_for or now >= until:
                return
            junk = self._io(self._serial.read, READ_CHUNK)
            if junk:
                self._junk(junk)
                quiet_since = time.monotonic()

    def _read_reply(self, kind: int, deadline: float) -> tuple[Reply, bool]:
        """Read the reply to the command just sent, in the link's protocol version."""
        if self.protocol_version == 2:
            return self._read_v2(kind, deadline), True
        return self._read_v1(kind, deadline)

    def _read_v2(self, kind: int, deadline: float) -> Reply:
        """Read until the v2 reply with the request's seq and a good CRC, or raise.

        Frames with a wrong CRC or another seq (a late reply) are rejected and
        the reading goes on; once the line has been quiet for :data:`QUIET_GAP`
        after a rejected frame, the reply counts as lost (:class:`ProtocolError`),
        so that time is left to ask the robot where it is.
        """
        buffer = bytearray()
        rejected = junk = 0
        last_rx = time.monotonic()
        while True:
            now = time.monotonic()
            if now >= deadline or (rejected and now - last_rx >= QUIET_GAP):
                return self._fail(kind, deadline, bytes(buffer), junk, rejected=rejected)
            size = READ_CHUNK if junk else max(1, wire.V2_REPLY_SIZE - len(buffer))
            chunk = self._io(self._serial.read, size)
            if chunk:
                buffer += chunk
                last_rx = time.monotonic()
            scan = wire.find_v2_reply(buffer, self._expect_seq, rows=self.rows, cols=self.cols,
                                      expect_type=kind)
            if scan.rejected:
                rejected += scan.rejected
                self.stats.rejected_frames += scan.rejected
            if scan.start:
                self._junk(bytes(buffer[:scan.start]))
                junk += scan.start
            if scan.found is None:
                del buffer[:scan.start]
                continue
            self._record("rx", bytes(buffer[scan.start:scan.end]))
            self._junk(bytes(buffer[scan.end:]))
            self.stats.replies += 1
            if isinstance(scan.found, Nak):
                return self._refused(kind, scan.found)
            return scan.found

    def _refused(self, kind: int, nak: Nak):
        self.stats.protocol_errors += 1
        name = wire.COMMAND_NAMES[kind]
        if nak.code == wire.NAK_IMPOSSIBLE_MOVE and kind == wire.SET_SERVO_POSITION:
            message = ("The robot refused those servo settings (NAK 0x04) and kept its old ones: "
                       "check the servo ids and the ranges its firmware allows "
                       "(docs/hardware.md).")
        elif nak.code == wire.NAK_IMPOSSIBLE_MOVE:
            message = (f"The robot refused {name} as an impossible move (NAK 0x04) and did not "
                       f"move: its joints' limits differ from this link's {self.rows} × "
                       f"{self.cols} grid.")
        elif nak.code == wire.NAK_BAD_CRC:
            message = (f"The robot received {name} damaged (NAK 0x01, bad CRC) and did not carry "
                       f"it out. Check the cable or radio link.")
        else:
            message = (f"The robot does not understand {name} (NAK 0x{nak.code:02X}, "
                       f"{nak.meaning}): is its firmware older than this driver?")
        error = CommandRefused(message)
        error.code = nak.code
        raise error

    def _read_v1(self, kind: int, deadline: float) -> tuple[Reply, bool]:
        """Read until a valid reply or ``deadline``: ``(reply, clean)``.

        Reads what is needed for a reply; after junk, reads up to
        :data:`READ_CHUNK` at a time so that a flood is read as fast as it comes.
        """
        expect = kind if self.strict else None
        buffer = bytearray()
        skipped = 0
        while True:
            if time.monotonic() >= deadline:
                return self._fail(kind, deadline, bytes(buffer), skipped)
            size = READ_CHUNK if skipped else max(1, REPLY_SIZE - len(buffer))
            buffer += self._io(self._serial.read, size)
            if len(buffer) < REPLY_SIZE:
                continue
            reply, start = wire.find_reply(buffer, rows=self.rows, cols=self.cols,
                                               expect_type=expect)
            if start:
                self._junk(bytes(buffer[:start]))
                skipped += start
                del buffer[:start]
            if reply is not None:
                self._record("rx", bytes(buffer[:REPLY_SIZE]))
                self.stats.replies += 1
                trailing = bytes(buffer[REPLY_SIZE:])
                if trailing:
                    self._junk(trailing)
                clean = not skipped and not trailing and not self._waiting()
                if skipped:
                    self.stats.resyncs += 1
                return reply, clean

    def _fail(self, kind: int, deadline: float, partial: bytes, skipped: int, *,
              rejected: int = 0):
        name = wire.COMMAND_NAMES[kind]
        if partial:
            self._junk(partial)
        if rejected:
            self.stats.protocol_errors += 1
            raise ProtocolError(
                f"The robot's reply to {name} on {self.port} was rejected: {rejected} frame(s) "
                f"with a wrong CRC or another sequence number (damaged on the way, or a late "
                f"reply to an earlier command), and no good one.")
        if not partial and not skipped:
            self.stats.timeouts += 1
            moved = " It may or may not have moved." if kind == wire.WALK_AND_RETURN else ""
            raise RobotTimeout(
                f"The robot did not answer {name} within {self.timeout:g} s on {self.port}."
                f"{moved} Is it switched on and in range? (Allow more time with timeout=...)")
        self.stats.protocol_errors += 1
        what = (f"an incomplete reply ({partial.hex(' ')})" if partial and not skipped
                else f"{skipped + len(partial)} bytes that are not a valid reply")
        raise ProtocolError(
            f"The robot sent {what} to {name} within {self.timeout:g} s on {self.port}. Check the "
            f"baud rate ({self.baudrate}), the cable or radio link, and the firmware.")

    # --- bytes on the line ----------------------------------------------------------------

    def _request(self, frame: bytes) -> None:
        """Send a command built in v1 framing, wrapped in a v2 frame with the next seq on v2."""
        if self.protocol_version == 2:
            self._expect_seq, self._seq = self._seq, (self._seq + 1) & 0xFF
            frame = wire.v2_request(self._expect_seq, frame)
        self._write(frame)

    def _write(self, frame: bytes) -> None:
        self._record("tx", frame)
        self.stats.commands += 1
        self._io(self._serial.write, frame)

    def _waiting(self) -> int:
        return self._io(lambda: self._serial.in_waiting)

    def _io(self, operation, *args):
        """Run one pyserial call; turn its failures into robot errors."""
        try:
            result = operation(*args)
        except serial.SerialTimeoutException:
            self.stats.timeouts += 1
            self._dirty = True
            raise RobotTimeout(f"Writing to {self.port} took longer than {self.timeout:g} s: "
                               f"is the line blocked (flow control, a full radio buffer)?") from None
        except (serial.SerialException, OSError) as error:
            self._check_busy()
            self._lost = (f"The connection to the robot on {self.port} was lost ({error}). Check "
                          f"the cable, the radio link and the power, then reconnect "
                          f"(robot.reconnect()).")
            raise RobotDisconnected(self._lost) from None
        if isinstance(result, bytes) and result:
            self.stats.bytes_received += len(result)
            self._recent = (self._recent + result)[-2 * len(wire.BUSY_NOTICE):]
            self._check_busy()
        return result

    def _check_busy(self) -> None:
        """A virtual robot on TCP that serves someone else says so: a clear error, at once."""
        if wire.BUSY_PREFIX in self._recent:
            self._lost = (f"The robot at {self.port} is busy: another client is connected to it "
                          f"(another notebook, terminal or program). Close that connection, or "
                          f"wait until it has left, then connect again.")
            raise PortError(self._lost)

    def _record(self, direction: str, data: bytes) -> None:
        if direction == "tx":
            self.stats.bytes_sent += len(data)
        if self.log.maxlen:
            self.log.append(LogRecord(time.monotonic(), direction, data))

    def _junk(self, data: bytes) -> None:
        if data:
            self.stats.junk_bytes += len(data)
            self._record("junk", data)
