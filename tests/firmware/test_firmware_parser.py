"""The firmware's frame parser (firmware/src/protocol.c, compiled for this computer) cuts any
byte stream into the same frames, hellos and NAKs as crawlerlib's FrameParser, the virtual
robot's: random streams of good, damaged, torn and foreign frames, over many seeds."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from crawlerlib.robot import protocol as wire

pytestmark = pytest.mark.firmware

COMMANDS = [wire.WALK_AND_RETURN, wire.GET_CURRENT_STATE, wire.SET_SERVO_POSITION]


def _chunk(rng) -> bytes:
    """One piece of a stream: a frame (good or not), part of one, or noise."""
    kind = rng.integers(9)
    data_for = {t: bytes(rng.integers(0, 256, n).tolist()) for t, n in wire.COMMAND_LENGTHS.items()}
    kind_byte = int(rng.choice(COMMANDS + [0x15, 0x30, 0x55, int(rng.integers(256))]))
    if kind == 0:  # a good v1 command
        t = int(rng.choice(COMMANDS))
        return bytes((t, wire.COMMAND_LENGTHS[t])) + data_for[t]
    if kind == 1:  # a v1 frame with a wrong length byte
        return bytes((int(rng.choice(COMMANDS)), int(rng.integers(0, 30))))
    if kind == 2:  # a hello with any version
        return bytes((wire.HELLO, int(rng.choice([1, 1, 0, 2])), int(rng.integers(0, 4))))
    if kind == 3:  # a good v2 command
        t = int(rng.choice(COMMANDS))
        return wire.v2_frame(int(rng.integers(256)), t, data_for[t])
    if kind == 4:  # a v2 frame of any type and length, maybe with a damaged CRC
        frame = bytearray(wire.v2_frame(int(rng.integers(256)), kind_byte,
                                        bytes(rng.integers(0, 256, int(rng.integers(0, 30))).tolist())))
        if rng.random() < 0.5:
            frame[-1] ^= int(rng.integers(1, 256))
        return bytes(frame)
    if kind == 5:  # a torn frame: the start of one of the above
        frame = _chunk(rng)
        return frame[:int(rng.integers(0, len(frame) + 1))]
    if kind == 6:  # a byte flipped in a good v2 frame
        t = int(rng.choice(COMMANDS))
        frame = bytearray(wire.v2_frame(int(rng.integers(256)), t, data_for[t]))
        frame[int(rng.integers(len(frame)))] ^= 1 << int(rng.integers(8))
        return bytes(frame)
    return bytes(rng.integers(0, 256, int(rng.integers(1, 6))).tolist())  # noise


def _expected(stream: bytes) -> list[str]:
    lines = []
    for event in wire.FrameParser().feed(stream):
        if isinstance(event, wire.Hello):
            if event.version >= 1:  # a hello for version 0 is not answered
                lines.append(f"hello {min(event.version, wire.HIGHEST_VERSION)}")
        elif isinstance(event, wire.BadFrame):
            lines.append(f"nak {event.seq} {event.code}")
        else:
            seq = event.seq if event.version == 2 else 0
            lines.append(f"cmd {event.version} {seq} {event.type} {event.data.hex() or '-'}")
    return lines


@pytest.mark.parametrize("seed", range(0, 200, 20))
def test_the_firmware_and_the_virtual_robot_cut_streams_alike(firmware_build, seed):
    parse = firmware_build[1].parent / "parse_stream"
    for offset in range(20):
        rng = np.random.default_rng(seed + offset)
        stream = b"".join(_chunk(rng) for _ in range(150))
        got = subprocess.run([str(parse)], input=stream, capture_output=True, check=True).stdout
        expected = _expected(stream)
        assert got.decode().splitlines() == expected, f"seed {seed + offset}: {stream.hex(' ')}"
        assert len(expected) > 50  # the stream is not just noise
