"""The crawler's serial protocol as pure bytes: build commands, read replies. No I/O here.

It is the protocol of the Teachingbox's ``CrawlerEnvironment`` (the paper's
robot), so a robot built from the paper's plans works unchanged: 19,200 baud,
8 data bits, no parity, 1 stop bit, and frames ``[type][length][data × length]``.

=======================  ======  ======  ================================================
command                  type    length  data
=======================  ======  ======  ================================================
WALK_AND_RETURN          0x1B    1       the action: UP 0, DOWN 1, LEFT 2, RIGHT 3
GET_CURRENT_STATE        0x1E    0       (none)
SET_SERVO_POSITION       0x20    24      six big-endian int32: x servo id, x min, x max,
                                         y servo id, y min, y max
reply                    (type)  3       x (column), y (row), reward (signed byte)
=======================  ======  ======  ================================================

The original driver never checked the reply's type byte, so what the original
firmware puts there is unknown. Our virtual robot echoes the command's type;
:func:`parse_reply` accepts any type byte unless asked for the echo
(``expect_type``). Version 1 has no checksum: length and ranges are all a
receiver can check.

**Version 2** (optional, negotiated with a hello in v1 framing, ``30 01 02``)
wraps the same commands and replies in ``A5 | seq | type | len | data | crc``:
a sequence number the reply echoes and a CRC-8 (SMBUS: polynomial 0x07, init
0, over seq, type, len and data). A robot speaks both, frame by frame
(:class:`FrameParser`); a v2 robot answers a damaged or unknown v2 request
with a NAK (type 0x15). docs/protocol.md specifies both byte by byte.

The driver (:mod:`crawlerlib.robot.driver`) and the virtual robot
(:mod:`crawlerlib.robot.virtual`) both use this module, so they cannot
disagree about a byte.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from crawlerlib._validate import check_int
from crawlerlib.robot.errors import ProtocolError
from crawlerlib.worlds.actions import Action, check_action

BAUDRATE = 19200
#: 8N1: a start bit, 8 data bits and a stop bit carry one byte.
BITS_PER_BYTE = 10

WALK_AND_RETURN = 0x1B
GET_CURRENT_STATE = 0x1E
SET_SERVO_POSITION = 0x20

#: The data length of each command.
COMMAND_LENGTHS = {WALK_AND_RETURN: 1, GET_CURRENT_STATE: 0, SET_SERVO_POSITION: 24}
COMMAND_NAMES = {WALK_AND_RETURN: "WALK_AND_RETURN", GET_CURRENT_STATE: "GET_CURRENT_STATE",
                 SET_SERVO_POSITION: "SET_SERVO_POSITION"}

REPLY_DATA_LENGTH = 3
#: A reply is type, length and three data bytes.
REPLY_SIZE = 2 + REPLY_DATA_LENGTH

# --- version 2 ---
HELLO = 0x30
#: The highest protocol version this library speaks.
HIGHEST_VERSION = 2
V2_SYNC = 0xA5
NAK = 0x15
NAK_BAD_CRC, NAK_UNKNOWN_COMMAND, NAK_BAD_LENGTH, NAK_IMPOSSIBLE_MOVE = 0x01, 0x02, 0x03, 0x04
NAK_MEANINGS = {NAK_BAD_CRC: "bad CRC", NAK_UNKNOWN_COMMAND: "unknown command",
                NAK_BAD_LENGTH: "bad length", NAK_IMPOSSIBLE_MOVE: "impossible move"}
#: Sync, seq, type, len and crc around the data.
V2_OVERHEAD = 5
V2_REPLY_SIZE = V2_OVERHEAD + REPLY_DATA_LENGTH
#: What a virtual robot on TCP sends a second client before it hangs up: ASCII, so no v1
#: reply (its second byte would be 0x03) and no v2 frame (0xA5) can be read in it.
BUSY_NOTICE = b"BUSY crawler robot: another client is connected; try again when it has left\r\n"
#: The driver recognises the notice by its start.
BUSY_PREFIX = BUSY_NOTICE[:18]
#: The longest data a command carries (SET_SERVO_POSITION); a longer v2 length is no frame.
MAX_DATA_LENGTH = max(COMMAND_LENGTHS.values())

_INT32 = (-(2**31), 2**31 - 1)


def wire_time(n_bytes: int, baudrate: int = BAUDRATE) -> float:
    """Seconds that ``n_bytes`` take on the wire (8N1: 10 bits a byte)."""
    return n_bytes * BITS_PER_BYTE / baudrate


# --- commands (host → robot) ------------------------------------------------------------------

def walk_frame(action: int) -> bytes:
    """``WALK_AND_RETURN``: move one joint one position; the robot replies with state and reward."""
    return bytes((WALK_AND_RETURN, 1, check_action(action)))


def state_frame() -> bytes:
    """``GET_CURRENT_STATE``: ask where the joints are (the robot does not move)."""
    return bytes((GET_CURRENT_STATE, 0))


def servo_frame(x_id: int, x_min: int, x_max: int, y_id: int, y_min: int, y_max: int) -> bytes:
    """``SET_SERVO_POSITION``: which servos drive x and y, and the range each one sweeps."""
    values = (x_id, x_min, x_max, y_id, y_min, y_max)
    names = ("x_id", "x_min", "x_max", "y_id", "y_min", "y_max")
    for name, value in zip(names, values):
        if isinstance(value, bool) or not isinstance(value, int) or not (
                _INT32[0] <= value <= _INT32[1]):
            raise ValueError(f"{name} must be a whole number that fits in 32 bits, got {value!r}")
    if x_min > x_max or y_min > y_max:
        raise ValueError(f"the minimum must not exceed the maximum, got x {x_min}..{x_max}, "
                         f"y {y_min}..{y_max}")
    return bytes((SET_SERVO_POSITION, 24)) + struct.pack(">6i", *values)


@dataclass(frozen=True)
class Command:
    """A command as the robot receives it: ``version`` 1 or 2, and for v2 its ``seq``."""

    type: int
    data: bytes
    version: int = 1
    seq: int | None = None

    @property
    def name(self) -> str:
        return COMMAND_NAMES.get(self.type, f"0x{self.type:02X}")

    @property
    def action(self) -> int:
        """The action byte of a ``WALK_AND_RETURN`` (may be out of range: check it)."""
        return self.data[0]

    @property
    def servos(self) -> tuple[int, ...]:
        """The six numbers of a ``SET_SERVO_POSITION``."""
        return struct.unpack(">6i", self.data)


class CommandParser:
    """Cuts a byte stream into commands, the way a firmware reads its serial line.

    A byte that cannot start a known command (noise on the radio) is dropped
    and counted, so the parser finds the next command by itself.
    """

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.dropped = 0

    def feed(self, data: bytes) -> list[Command]:
        """Add received bytes; return the commands completed by them."""
        self.buffer += data
        commands = []
        while self.buffer:
            kind = self.buffer[0]
            length = COMMAND_LENGTHS.get(kind)
            if length is None or (len(self.buffer) > 1 and self.buffer[1] != length):
                del self.buffer[0]
                self.dropped += 1
                continue
            if len(self.buffer) < 2 + length:
                break
            commands.append(Command(kind, bytes(self.buffer[2:2 + length])))
            del self.buffer[:2 + length]
        return commands

    def discard_partial(self) -> int:
        """Forget a half-received command (a firmware does this after a pause); returns its size."""
        count = len(self.buffer)
        self.dropped += count
        self.buffer.clear()
        return count


# --- replies (robot → host) -------------------------------------------------------------------

def clamp_reward(reward: float) -> int:
    """The reward as the firmware sends it: rounded to whole ticks, clamped to a signed byte."""
    return max(-128, min(127, int(round(reward))))


def reply_frame(kind: int, x: int, y: int, reward: float) -> bytes:
    """The robot's reply ``[kind][3][x][y][reward]`` (reward clamped to −128..127)."""
    for name, value in (("x", x), ("y", y)):
        if not 0 <= value <= 255:
            raise ValueError(f"{name} must be between 0 and 255, got {value!r}")
    return bytes((kind & 0xFF, REPLY_DATA_LENGTH, x, y, clamp_reward(reward) & 0xFF))


@dataclass(frozen=True)
class Reply:
    """A reply: the joints' position ``(x, y)`` = (column, row) and the reward in ticks."""

    type: int
    x: int
    y: int
    reward: int
    seq: int | None = None

    @property
    def cell(self) -> tuple[int, int]:
        """``(row, col)``, the order cells use everywhere else."""
        return self.y, self.x


def parse_reply(frame: bytes, *, rows: int = 5, cols: int = 5,
                expect_type: int | None = None) -> Reply:
    """Check and decode exactly one reply frame.

    Args:
        frame: 5 bytes.
        rows, cols: the robot's grid; x and y must lie on it.
        expect_type: the type byte the reply must have (``None``: any).

    Raises:
        ProtocolError: saying which check failed.
    """
    if len(frame) != REPLY_SIZE:
        raise ProtocolError(f"a reply has {REPLY_SIZE} bytes, got {len(frame)}: {frame.hex(' ')}")
    kind, length, x, y, reward = frame
    if expect_type is not None and kind != expect_type:
        raise ProtocolError(f"the reply's type byte is 0x{kind:02X}, expected the command's "
                            f"0x{expect_type:02X}: {frame.hex(' ')}")
    if length != REPLY_DATA_LENGTH:
        raise ProtocolError(f"the reply's length byte is {length}, expected {REPLY_DATA_LENGTH}: "
                            f"{frame.hex(' ')}")
    if x >= cols or y >= rows:
        raise ProtocolError(f"the reply's position x={x}, y={y} is off the {rows} × {cols} grid: "
                            f"{frame.hex(' ')}")
    return Reply(kind, x, y, reward - 256 if reward > 127 else reward)


def find_reply(buffer: bytes | bytearray, *, rows: int = 5, cols: int = 5,
               expect_type: int | None = None) -> tuple[Reply | None, int]:
    """Look for the first valid reply in ``buffer`` (resynchronisation after garbage).

    Returns:
        ``(reply, start)``: the reply and the index where it starts, or
        ``(None, n)`` where ``n`` is how many leading bytes can never be part of a
        reply and may be thrown away.
    """
    last_start = len(buffer) - REPLY_SIZE
    find = buffer.find
    start = find(REPLY_DATA_LENGTH, 1) - 1  # a reply's second byte is its length, 3
    while 0 <= start <= last_start:
        kind, _, x, y, reward = buffer[start:start + REPLY_SIZE]
        if x < cols and y < rows and (expect_type is None or kind == expect_type):
            return Reply(kind, x, y, reward - 256 if reward > 127 else reward), start
        start = find(REPLY_DATA_LENGTH, start + 2) - 1
    return None, max(0, last_start + 1)



# --- version 2 (pure bytes) -------------------------------------------------------------------

def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS: polynomial 0x07, init 0x00, not reflected, no final xor.

    ``crc8(b"123456789") == 0xF4``. Version 2 computes it over seq, type, len
    and data (not over the sync byte 0xA5).
    """
    crc = 0
    for byte in data:
        crc = _CRC_TABLE[crc ^ byte]
    return crc


def hello_frame(version: int = HIGHEST_VERSION) -> bytes:
    """HELLO in v1 framing, ``30 01 <version>``: the host offers its highest version.

    A v2 robot answers with the same three bytes carrying the version it will
    speak; a v1 robot discards the unknown type byte and says nothing.
    """
    return bytes((HELLO, 1, check_int("version", version, 1, 255)))


def v2_frame(seq: int, type: int, data: bytes = b"") -> bytes:  # noqa: A002 - the spec's name
    """A v2 frame ``A5 | seq | type | len | data | crc`` (both directions)."""
    seq = check_int("seq", seq, 0, 255)
    type = check_int("type", type, 0, 255)  # noqa: A001
    data = bytes(data)
    if len(data) > 255:
        raise ValueError(f"data must be at most 255 bytes long, got {len(data)}")
    body = bytes((seq, type, len(data))) + data
    return bytes((V2_SYNC,)) + body + bytes((crc8(body),))


def v2_request(seq: int, v1_frame: bytes) -> bytes:
    """The v2 frame of a command built by :func:`walk_frame` & co (same type and data)."""
    return v2_frame(seq, v1_frame[0], v1_frame[2:])


def v2_reply_frame(seq: int, kind: int, x: int, y: int, reward: float) -> bytes:
    """A v2 reply: the v1 reply's type and data in a v2 frame with the request's seq."""
    return v2_frame(seq, kind, reply_frame(kind, x, y, reward)[2:])


def nak_frame(seq: int, code: int) -> bytes:
    """A v2 NAK: type 0x15, one data byte, the error code (see ``NAK_MEANINGS``)."""
    return v2_frame(seq, NAK, bytes((check_int("code", code, 0, 255),)))


@dataclass(frozen=True)
class Nak:
    """A v2 robot's refusal of request ``seq``: ``code`` says why (``NAK_MEANINGS``)."""

    seq: int
    code: int

    @property
    def meaning(self) -> str:
        return NAK_MEANINGS.get(self.code, f"error 0x{self.code:02X}")


def parse_v2_reply(frame: bytes, *, seq: int | None = None, rows: int = 5, cols: int = 5,
                   expect_type: int | None = None) -> Reply | Nak:
    """Check and decode exactly one v2 reply or NAK frame (``seq``: the one it must echo).

    Raises:
        ProtocolError: saying which check failed (sync, length, CRC, seq, type, range).
    """
    frame = bytes(frame)
    shown = frame.hex(" ")
    if len(frame) < V2_OVERHEAD or frame[0] != V2_SYNC:
        raise ProtocolError(f"a v2 frame starts with A5 and has at least {V2_OVERHEAD} bytes, "
                            f"got {shown}")
    if len(frame) != V2_OVERHEAD + frame[3]:
        raise ProtocolError(f"the frame's length byte says {frame[3]} data bytes, but it has "
                            f"{len(frame) - V2_OVERHEAD}: {shown}")
    if crc8(frame[1:-1]) != frame[-1]:
        raise ProtocolError(f"the frame's CRC is 0x{frame[-1]:02X}, its bytes give "
                            f"0x{crc8(frame[1:-1]):02X}: {shown}")
    got_seq, kind, length, data = frame[1], frame[2], frame[3], frame[4:-1]
    if seq is not None and got_seq != seq:
        raise ProtocolError(f"the frame answers request {got_seq}, expected {seq}: {shown}")
    if kind == NAK and length == 1:
        return Nak(got_seq, data[0])
    if length != REPLY_DATA_LENGTH:
        raise ProtocolError(f"a reply has {REPLY_DATA_LENGTH} data bytes, got {length}: {shown}")
    if expect_type is not None and kind != expect_type:
        raise ProtocolError(f"the reply's type byte is 0x{kind:02X}, expected 0x{expect_type:02X}: "
                            f"{shown}")
    if data[0] >= cols or data[1] >= rows:
        raise ProtocolError(f"the reply's position x={data[0]}, y={data[1]} is off the "
                            f"{rows} × {cols} grid: {shown}")
    return Reply(kind, data[0], data[1], data[2] - 256 if data[2] > 127 else data[2], got_seq)


@dataclass
class V2Scan:
    """What :func:`find_v2_reply` found in a buffer.

    Attributes:
        found: the reply or NAK to the expected ``seq`` (``None``: not yet).
        start: where ``found`` starts; with nothing found, how many leading
            bytes can be thrown away.
        end: where ``found`` ends.
        rejected: whole frames thrown away on the way: a wrong CRC, or a valid
            frame for another seq (a late reply), of another type, or off the grid.
    """

    found: Reply | Nak | None
    start: int
    end: int
    rejected: int


def find_v2_reply(buffer: bytes | bytearray, seq: int, *, rows: int = 5, cols: int = 5,
                  expect_type: int | None = None) -> V2Scan:
    """Look for the v2 reply (or NAK) to request ``seq`` in ``buffer``.

    A frame with a wrong CRC is skipped byte by byte (its length byte may be
    damaged too); a frame with a valid CRC that is not the answer (another
    seq, another type, off the grid) is skipped whole and counted as rejected.
    """
    rejected = 0
    start = buffer.find(V2_SYNC)
    while start >= 0:
        if len(buffer) < start + 4:
            return V2Scan(None, start, start, rejected)
        length = buffer[start + 3]
        if length not in (1, REPLY_DATA_LENGTH):  # no reply or NAK is this long
            start = buffer.find(V2_SYNC, start + 1)
            continue
        end = start + V2_OVERHEAD + length
        if len(buffer) < end:
            return V2Scan(None, start, start, rejected)
        body = bytes(buffer[start + 1:end - 1])
        if crc8(body) != buffer[end - 1]:
            rejected += 1
            start = buffer.find(V2_SYNC, start + 1)
            continue
        got_seq, kind = body[0], body[1]
        data = body[3:]
        if got_seq == seq and kind == NAK and length == 1:
            return V2Scan(Nak(got_seq, data[0]), start, end, rejected)
        if (got_seq == seq and length == REPLY_DATA_LENGTH and data[0] < cols and data[1] < rows
                and (expect_type is None or kind == expect_type)):
            reward = data[2] - 256 if data[2] > 127 else data[2]
            return V2Scan(Reply(kind, data[0], data[1], reward, got_seq), start, end, rejected)
        rejected += 1
        start = buffer.find(V2_SYNC, end)
    return V2Scan(None, len(buffer), len(buffer), rejected)


@dataclass(frozen=True)
class Hello:
    """A HELLO received by the robot: the highest ``version`` the host speaks."""

    version: int


@dataclass(frozen=True)
class BadFrame:
    """A complete v2 frame the robot cannot carry out: it answers NAK ``code`` with ``seq``."""

    seq: int
    code: int


def _v2_request(body: bytes, crc: int) -> Command | BadFrame:
    seq, kind, data = body[0], body[1], body[3:]
    if crc8(body) != crc:
        return BadFrame(seq, NAK_BAD_CRC)
    if kind not in COMMAND_LENGTHS:
        return BadFrame(seq, NAK_UNKNOWN_COMMAND)
    if len(data) != COMMAND_LENGTHS[kind]:
        return BadFrame(seq, NAK_BAD_LENGTH)
    return Command(kind, data, version=2, seq=seq)


class FrameParser(CommandParser):
    """The robot's reader for both versions, frame by frame (a robot that reboots still
    understands v2).

    A byte 0xA5 starts a v2 frame; a known v1 type byte starts a v1 frame;
    ``30 01 v`` is a HELLO; any other byte is dropped (resynchronisation). A v2
    frame with a wrong CRC, an unknown type or a length that does not belong
    to its type becomes a :class:`BadFrame` (answered with a NAK); a v2 length
    above the longest command's is no frame, and its 0xA5 is dropped.

    Args:
        v1_only: behave like a v1 robot (0xA5 and HELLO are bytes to drop).
    """

    def __init__(self, *, v1_only: bool = False) -> None:
        super().__init__()
        self.v1_only = bool(v1_only)

    def feed(self, data: bytes) -> list[Command | Hello | BadFrame]:
        self.buffer += data
        out: list[Command | Hello | BadFrame] = []
        buffer = self.buffer
        while buffer:
            kind = buffer[0]
            if kind == V2_SYNC and not self.v1_only:
                if len(buffer) < 4:
                    break
                length = buffer[3]
                if length > MAX_DATA_LENGTH:
                    self._drop(1)
                    continue
                end = V2_OVERHEAD + length
                if len(buffer) < end:
                    break
                body, crc = bytes(buffer[1:end - 1]), buffer[end - 1]
                del buffer[:end]  # a damaged frame goes whole: its bytes are not v1 commands
                out.append(_v2_request(body, crc))
                continue
            if kind == HELLO and not self.v1_only:
                if len(buffer) < 2:
                    break
                if buffer[1] != 1:
                    self._drop(1)
                    continue
                if len(buffer) < 3:
                    break
                out.append(Hello(buffer[2]))
                del buffer[:3]
                continue
            length = COMMAND_LENGTHS.get(kind)
            if length is None or (len(buffer) > 1 and buffer[1] != length):
                self._drop(1)
                continue
            if len(buffer) < 2 + length:
                break
            out.append(Command(kind, bytes(buffer[2:2 + length])))
            del buffer[:2 + length]
        return out

    def _drop(self, n: int) -> None:
        del self.buffer[:n]
        self.dropped += n


ACTION_NAMES = {a.value: a.name for a in Action}
