"""The firmware's side of the protocol, byte by byte, over the simulated robot's pty:
v1 and v2 frames (each answered in its own framing), the HELLO, the NAKs, and the faults the
firmware can see: a torn frame, garbage, an unknown command. Waits poll the harness's
simulated clock, never a fixed sleep."""

from __future__ import annotations

import numpy as np
import pytest
import serial

pytestmark = pytest.mark.firmware

#: The firmware drops a partial frame 100 ms after its last byte; waiting 150 ms of
#: simulated time covers the byte time and the firmware's wake-up (one servo phase).
TORN_QUIET_US = 150_000


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS, written out here so the test does not trust the code it checks."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def v2(seq: int, kind: int, data: bytes = b"") -> bytes:
    body = bytes((seq, kind, len(data))) + data
    return b"\xa5" + body + bytes((crc8(body),))


def nak(seq: int, code: int) -> bytes:
    return v2(seq, 0x15, bytes((code,)))


@pytest.fixture
def port(sim):
    with serial.Serial(sim.link, 19200, timeout=5.0) as line:
        yield line


def exchange(port, frame: bytes, size: int) -> bytes:
    port.write(frame)
    reply = port.read(size)
    assert len(reply) == size, f"expected {size} bytes, got {reply.hex(' ')}"
    return reply


def test_the_tests_crc_is_crc8_smbus():
    assert crc8(b"123456789") == 0xF4


def test_v1_frames_are_answered_like_the_teachingbox_robot(port, sim):
    assert exchange(port, b"\x1e\x00", 5) == b"\x1e\x03\x00\x00\x00"
    assert exchange(port, b"\x1b\x01\x01", 5) == b"\x1b\x03\x00\x01\x00"  # DOWN: A0 -> A1
    # An impossible move (UP is fine, LEFT at column A is not) and an action byte that is
    # no action: the unchanged state, reward 0, and nothing moved.
    assert exchange(port, b"\x1b\x01\x02", 5) == b"\x1b\x03\x00\x01\x00"
    assert exchange(port, b"\x1b\x01\x07", 5) == b"\x1b\x03\x00\x01\x00"
    assert [(m.before, m.action, m.after) for m in sim.moves()] == [((0, 0), 1, (1, 0))]


def test_hello_is_answered_with_the_version_the_firmware_will_speak(port):
    assert exchange(port, b"\x30\x01\x02", 3) == b"\x30\x01\x02"
    assert exchange(port, b"\x30\x01\x05", 3) == b"\x30\x01\x02"  # a newer host: v2
    assert exchange(port, b"\x30\x01\x01", 3) == b"\x30\x01\x01"  # a v1 host: v1


def test_v2_frames_echo_the_seq_and_carry_a_crc(port, sim):
    assert exchange(port, v2(0, 0x1E), 8) == v2(0, 0x1E, b"\x00\x00\x00")
    assert exchange(port, v2(1, 0x1B, b"\x01"), 8) == v2(1, 0x1B, b"\x00\x01\x00")
    assert exchange(port, v2(255, 0x1E), 8) == v2(255, 0x1E, b"\x00\x01\x00")
    # stateless about the version: the next v1 frame gets a v1 answer
    assert exchange(port, b"\x1e\x00", 5) == b"\x1e\x03\x00\x01\x00"
    assert len(sim.moves()) == 1


@pytest.mark.parametrize("frame, expected", [
    (v2(3, 0x1E)[:-1] + b"\x00", nak(3, 0x01)),           # bad CRC
    (v2(4, 0x55), nak(4, 0x02)),                          # unknown command
    (v2(5, 0x30, b"\x02"), nak(5, 0x02)),                 # HELLO is not a v2 command
    (v2(6, 0x1B), nak(6, 0x03)),                          # WALK without its action byte
    (v2(7, 0x1E, b"\x00"), nak(7, 0x03)),                 # GET_CURRENT_STATE with data
    (b"\xa5\x08\x20\x19", b""),                           # longer than any: no frame, noise
    (v2(9, 0x1B, b"\x00"), nak(9, 0x04)),                 # UP at row 0: impossible
    (v2(10, 0x1B, b"\x09"), nak(10, 0x04)),               # not an action
], ids=["bad-crc", "unknown", "hello-in-v2", "walk-short", "state-long", "too-long",
        "impossible", "no-action"])
def test_v2_faults_get_a_nak_and_move_nothing(port, sim, frame, expected):
    answer = expected + v2(11, 0x1E, b"\x00\x00\x00")
    assert exchange(port, frame + v2(11, 0x1E), len(answer)) == answer
    assert sim.moves() == []


def test_v1_unknown_commands_and_bad_lengths_are_dropped_silently(port, sim):
    # 0x55 is no command; 0x1B with length 2 is no WALK; both vanish, the query is answered
    frame = b"\x55\x00" + b"\x1b\x02\x03\x03" + b"\x1e\x00"
    assert exchange(port, frame, 5) == b"\x1e\x03\x00\x00\x00"
    assert sim.moves() == []
    assert exchange(port, b"\x1e\x00", 5) == b"\x1e\x03\x00\x00\x00"  # and nothing came late


@pytest.mark.parametrize("torn, rest, reply", [
    (b"\x1b\x01", b"\x03\x1e\x00", b"\x1e\x03\x00\x00\x00"),
    (v2(1, 0x1B, b"\x03")[:4], v2(2, 0x1E), v2(2, 0x1E, b"\x00\x00\x00")),
], ids=["v1", "v2"])
def test_a_torn_frame_is_discarded_after_100_ms(port, sim, torn, rest, reply):
    before = sim.state().rx_bytes
    port.write(torn)
    sim.wait_quiet(before + len(torn), TORN_QUIET_US)
    # Had the firmware kept the torn start, the next bytes would complete it into a walk.
    assert exchange(port, rest, len(reply)) == reply
    assert sim.moves() == []


def test_the_same_bytes_in_one_piece_are_a_walk(port, sim):
    """The control of the torn-frame test: without the pause the bytes do make a walk."""
    assert exchange(port, b"\x1b\x01\x03", 5) == b"\x1b\x03\x01\x00\x00"
    assert [(m.before, m.action) for m in sim.moves()] == [((0, 0), 3)]


def test_garbage_before_a_frame_is_skipped(port, sim):
    rng = np.random.default_rng(0)
    starts = {0x1B, 0x1E, 0x20, 0x30, 0xA5}  # bytes that can start a frame
    # (Debian's simavr 1.6 uart_pty stalls on a write of 512 bytes or more until the AVR
    # sends something, so each write here stays below that.)
    garbage = bytes(b for b in rng.integers(0, 256, 480) if b not in starts)
    assert len(garbage) > 400
    assert exchange(port, garbage + b"\x1e\x00", 5) == b"\x1e\x03\x00\x00\x00"
    assert exchange(port, garbage + v2(0, 0x1B, b"\x01"), 8) == v2(0, 0x1B, b"\x00\x01\x00")
    assert [(m.before, m.action) for m in sim.moves()] == [((0, 0), 1)]


def test_v2_garbage_gets_naks_only_and_the_robot_stays_put(port, sim):
    rng = np.random.default_rng(1)
    commands = {0x1B, 0x1E, 0x20, 0x30}  # keep out v1 frames: v1 cannot tell noise from a walk
    garbage = bytes(b for b in rng.integers(0, 256, 400) if b not in commands)
    garbage = b"".join(b"\xa5" + garbage[i:i + 9] for i in range(0, len(garbage), 9))
    before = sim.state().rx_bytes
    port.write(garbage)
    sim.wait_quiet(before + len(garbage), TORN_QUIET_US)
    port.write(b"\x1e\x00")
    answer = port.read_until(b"\x1e\x03\x00\x00\x00")
    assert answer.endswith(b"\x1e\x03\x00\x00\x00"), answer.hex(" ")
    naks = answer[:-5]
    assert len(naks) % 6 == 0 and len(naks) > 0
    frames = [naks[i:i + 6] for i in range(0, len(naks), 6)]
    assert all(f[0] == 0xA5 and f[2:4] == b"\x15\x01" and f[5] == crc8(f[1:5]) for f in frames)
    assert {f[4] for f in frames} <= {0x01, 0x02, 0x03}
    assert sim.moves() == []
