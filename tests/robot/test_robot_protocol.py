"""The protocol module: pure bytes, checked against the Teachingbox's frame layout."""

from __future__ import annotations

import struct

import pytest

from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.errors import ProtocolError


def test_command_frames_match_the_teachingbox_layout():
    assert protocol.walk_frame(Action.UP) == b"\x1b\x01\x00"
    assert protocol.walk_frame(Action.RIGHT) == b"\x1b\x01\x03"
    assert protocol.state_frame() == b"\x1e\x00"
    frame = protocol.servo_frame(2, 100, 116, 6, 100, 116)
    assert frame[:2] == b"\x20\x18" and len(frame) == 26
    assert frame[2:6] == b"\x00\x00\x00\x02"  # big-endian int32
    assert struct.unpack(">6i", frame[2:]) == (2, 100, 116, 6, 100, 116)


@pytest.mark.parametrize("bad", [4, -1, "UP", 1.0, True])
def test_walk_frame_rejects_bad_actions(bad):
    with pytest.raises(ValueError, match="action must be one of UP=0"):
        protocol.walk_frame(bad)


def test_servo_frame_checks_its_numbers():
    with pytest.raises(ValueError, match="x_min must be a whole number"):
        protocol.servo_frame(2, 1.5, 116, 6, 100, 116)
    with pytest.raises(ValueError, match="fits in 32 bits"):
        protocol.servo_frame(2, 100, 2**31, 6, 100, 116)
    with pytest.raises(ValueError, match="minimum must not exceed"):
        protocol.servo_frame(2, 120, 116, 6, 100, 116)


def test_reply_round_trip_with_signed_reward():
    frame = protocol.reply_frame(0x1B, 1, 3, -8)
    assert frame == b"\x1b\x03\x01\x03\xf8"
    reply = protocol.parse_reply(frame)
    assert (reply.type, reply.x, reply.y, reply.reward) == (0x1B, 1, 3, -8)
    assert reply.cell == (3, 1)


@pytest.mark.parametrize("reward, sent", [(17, 17), (17.6, 18), (-26, -26), (300, 127),
                                          (-300, -128), (127.4, 127), (-128.4, -128)])
def test_rewards_are_clamped_to_a_signed_byte(reward, sent):
    assert protocol.clamp_reward(reward) == sent
    assert protocol.parse_reply(protocol.reply_frame(0x1B, 0, 0, reward)).reward == sent


@pytest.mark.parametrize("frame, message", [
    (b"\x1b\x03\x01\x03", "a reply has 5 bytes, got 4"),
    (b"\x1b\x04\x01\x03\x00", "length byte is 4"),
    (b"\x1b\x03\x05\x03\x00", "off the 5 × 5 grid"),
    (b"\x1b\x03\x01\x05\x00", "off the 5 × 5 grid"),
])
def test_parse_reply_checks_length_and_ranges(frame, message):
    with pytest.raises(ProtocolError, match=message):
        protocol.parse_reply(frame)


def test_any_type_byte_is_accepted_unless_the_echo_is_required():
    frame = b"\x00\x03\x01\x02\x05"
    assert protocol.parse_reply(frame).x == 1
    with pytest.raises(ProtocolError, match="type byte is 0x00, expected the command's 0x1B"):
        protocol.parse_reply(frame, expect_type=protocol.WALK_AND_RETURN)


def test_find_reply_resynchronises_after_garbage():
    reply = protocol.reply_frame(0x1E, 2, 4, 0)
    buffer = b"hello\r\n\x03\x07" + reply + b"\x1b"
    found, start = protocol.find_reply(buffer)
    assert start == 9 and found == protocol.parse_reply(reply)
    # Nothing valid yet: all but the last 4 bytes can be thrown away.
    assert protocol.find_reply(b"garbage!") == (None, 4)
    assert protocol.find_reply(b"\x1b\x03") == (None, 0)


def test_command_parser_cuts_a_stream_and_drops_noise():
    parser = protocol.CommandParser()
    stream = b"\xff\x00" + protocol.walk_frame(1) + protocol.state_frame() + b"\x1b\x05"
    commands = parser.feed(stream[:4])
    commands += parser.feed(stream[4:])
    assert [(c.name, c.data) for c in commands] == [("WALK_AND_RETURN", b"\x01"),
                                                     ("GET_CURRENT_STATE", b"")]
    assert parser.dropped == 4  # 0xFF, 0x00, and 0x1B 0x05 (a walk has length 1)
    parser.feed(protocol.servo_frame(2, 100, 116, 6, 100, 116)[:10])
    assert parser.discard_partial() == 10
    (servo,) = parser.feed(protocol.servo_frame(2, 100, 116, 6, 100, 116))
    assert servo.servos == (2, 100, 116, 6, 100, 116)


def test_a_step_takes_4_2_ms_on_the_wire_at_19200_baud():
    step = len(protocol.walk_frame(0)) + protocol.REPLY_SIZE
    assert step == 8
    assert protocol.wire_time(step) == pytest.approx(0.004167, abs=1e-6)
