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
(``expect_type``). The protocol has no checksum: length and ranges are all a
receiver can check (see docs/protocol.md).

The driver (:mod:`crawlerlib.robot.driver`) and the virtual robot
(:mod:`crawlerlib.robot.virtual`) both use this module, so they cannot
disagree about a byte.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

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
    """A command as the robot receives it."""

    type: int
    data: bytes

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


ACTION_NAMES = {a.value: a.name for a in Action}
