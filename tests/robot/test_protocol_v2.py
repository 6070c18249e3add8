"""Protocol v2: hello, sequence numbers, CRC-8 and NAKs, byte for byte and against the driver."""

from __future__ import annotations

import pytest
from robot_helpers import TIMEOUT, walks

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot import protocol
from crawlerlib.robot.driver import RobotLink
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import CommandRefused, ProtocolError, RobotError
from crawlerlib.robot.protocol import BadFrame, Command, FrameParser, Hello, Nak
from crawlerlib.robot.virtual import Firmware, VirtualRobot

WALK, STATE = protocol.WALK_AND_RETURN, protocol.GET_CURRENT_STATE


# --- pure bytes -------------------------------------------------------------------------------

def test_crc8_is_crc8_smbus():
    assert protocol.crc8(b"123456789") == 0xF4  # the catalogue's check value
    assert protocol.crc8(b"") == 0 and protocol.crc8(b"\x00") == 0 and protocol.crc8(b"\x01") == 7


def test_frames_byte_for_byte():
    assert protocol.hello_frame() == b"\x30\x01\x02"
    walk = protocol.v2_request(0, protocol.walk_frame(Action.RIGHT))
    assert walk[:5] == b"\xa5\x00\x1b\x01\x03" and walk[5] == protocol.crc8(b"\x00\x1b\x01\x03")
    assert protocol.v2_frame(7, STATE) == b"\xa5\x07\x1e\x00" + bytes([protocol.crc8(b"\x07\x1e\x00")])
    reply = protocol.v2_reply_frame(0, WALK, 1, 3, -8)
    assert reply[:7] == b"\xa5\x00\x1b\x03\x01\x03\xf8" and len(reply) == protocol.V2_REPLY_SIZE
    with pytest.raises(ValueError, match="seq must be between 0 and 255, got 256"):
        protocol.v2_frame(256, WALK)


def test_find_v2_reply_takes_only_the_right_seq_with_a_good_crc():
    good = protocol.v2_reply_frame(5, WALK, 1, 3, 17)
    late = protocol.v2_reply_frame(4, WALK, 0, 3, 9)  # the previous request's reply
    damaged = bytearray(good)
    damaged[6] ^= 0x10
    scan = protocol.find_v2_reply(b"\x00noise" + late + bytes(damaged) + good, 5, expect_type=WALK)
    assert scan.found == protocol.Reply(WALK, 1, 3, 17, 5) and scan.rejected == 2
    assert protocol.find_v2_reply(good[:6], 5).found is None  # incomplete: wait
    assert protocol.find_v2_reply(good, 6).found is None  # another seq
    nak = protocol.find_v2_reply(protocol.nak_frame(5, protocol.NAK_BAD_CRC), 5).found
    assert nak == Nak(5, 1) and nak.meaning == "bad CRC"


def test_the_robot_reads_both_versions_frame_by_frame():
    parser = FrameParser()
    ok = protocol.v2_request(3, protocol.walk_frame(Action.DOWN))
    bad_crc = ok[:-1] + bytes([ok[-1] ^ 1])
    unknown = protocol.v2_frame(4, 0x77)
    bad_length = protocol.v2_frame(5, STATE, b"\x00")
    stream = (b"\xff" + ok + protocol.hello_frame() + protocol.state_frame() + bad_crc + unknown
              + bad_length + b"\xa5\x00\x1e\xc8")  # a v2 length of 200 is no frame
    got = parser.feed(stream[:7]) + parser.feed(stream[7:])
    assert got == [Command(WALK, b"\x01", 2, 3), Hello(2), Command(STATE, b""),
                   BadFrame(3, protocol.NAK_BAD_CRC), BadFrame(4, protocol.NAK_UNKNOWN_COMMAND),
                   BadFrame(5, protocol.NAK_BAD_LENGTH)]
    # A v1 robot drops the hello, but finds the v1 command inside a v2 frame: that is why
    # the host sends v2 frames only after the robot has answered the hello.
    assert FrameParser(v1_only=True).feed(ok + protocol.hello_frame() + protocol.state_frame()) \
        == [Command(WALK, b"\x01"), Command(STATE, b"")]


def test_a_damaged_v2_walk_is_not_carried_out_even_if_it_hides_a_v1_walk():
    firmware = Firmware(cl.recorded_robot(), start="A3")
    frame = bytearray(protocol.v2_request(9, protocol.walk_frame(Action.RIGHT)))
    frame[-1] ^= 0xFF
    (request,) = FrameParser().feed(bytes(frame))  # its bytes 1B 01 03 are not read as v1
    reply, _ = firmware.execute(request)
    assert reply == protocol.nak_frame(9, protocol.NAK_BAD_CRC) and firmware.cell == (3, 0)


def test_the_firmware_answers_in_the_framing_of_the_request():
    firmware = Firmware(cl.recorded_robot(), start="A3")
    assert firmware.execute(Hello(2))[0] == b"\x30\x01\x02"
    assert firmware.execute(Hello(7))[0] == b"\x30\x01\x02"  # it speaks 2 at most
    reply, _ = firmware.execute(Command(WALK, bytes([Action.RIGHT]), 2, 0))
    assert reply == protocol.v2_reply_frame(0, WALK, 1, 3, 17)
    v1_reply, _ = firmware.execute(Command(WALK, bytes([Action.RIGHT])))  # v1 next: v1 reply
    assert v1_reply == b"\x1b\x03\x02\x03\x11"
    # An impossible move: v1 answers the unchanged state, v2 a NAK 0x04.
    firmware = Firmware(cl.recorded_robot(), start="A3")
    assert firmware.execute(Command(WALK, bytes([Action.LEFT])))[0] == b"\x1b\x03\x00\x03\x00"
    assert firmware.execute(Command(WALK, bytes([Action.LEFT]), 2, 1))[0] == \
        protocol.nak_frame(1, protocol.NAK_IMPOSSIBLE_MOVE)


# --- the driver against the virtual robot -----------------------------------------------------

@pytest.fixture
def v2(virtual):
    env = CrawlerRobot(virtual.url, timeout=TIMEOUT, startup_timeout=1.0, protocol=2)
    yield env
    env.close()


def test_hello_negotiates_v2_and_every_frame_has_seq_and_crc(v2, virtual):
    assert v2.protocol_version == 2
    v2.reset()
    for action in [Action.RIGHT, Action.DOWN, Action.LEFT, Action.UP]:
        v2.step(action)
    sent = [r.data for r in v2.log if r.direction == "tx"]
    assert sent[1] == protocol.hello_frame()  # after the startup query, in v1 framing
    assert [frame[1] for frame in sent[2:]] == [0, 1, 2, 3, 4]  # seq from 0, one per request
    received = [r.data for r in v2.log if r.direction == "rx"][2:]
    assert all(f[0] == protocol.V2_SYNC and f[-1] == protocol.crc8(f[1:-1]) for f in received)
    assert [(e.after, e.reward) for e in walks(virtual)] == [((3, 1), 17), ((4, 1), 20),
                                                           ((4, 0), -6), ((3, 0), -8)]


@pytest.mark.parametrize("asked, spoken", [("auto", 2), (1, 1)])
def test_auto_speaks_v2_with_a_v2_robot_and_1_stays_on_v1(virtual, asked, spoken):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol=asked) as env:
        assert env.protocol_version == spoken
        env.reset()
        assert env.step(Action.RIGHT)[:2] == (env.state_index("B3"), 17.0)


def test_auto_falls_back_to_v1_on_a_v1_robot_and_2_says_why():
    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0, start="A3",
                      v1_only=True) as virtual:
        with CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol="auto") as env:
            assert env.protocol_version == 1
            env.reset()
            assert env.step(Action.RIGHT)[:2] == (env.state_index("B3"), 17.0)
            assert env.stats.timeouts == env.stats.protocol_errors == 0
        with pytest.raises(RobotError, match="does not speak protocol v2.*protocol='auto'"):
            CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol=2)
        for bad in (3, 2.0, True, "2"):
            with pytest.raises(ValueError, match="protocol must be 1 .* got"):
                CrawlerRobot(virtual.url, protocol=bad)


@pytest.mark.parametrize("version", [1, 2])
def test_a_forged_frame_before_the_real_reply(virtual, version):
    """v1 cannot tell a forged reply for the right cell from the real one (documented);
    v2 takes only the frame with the request's seq and a good CRC."""
    with CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol=version) as env:
        env.reset()
        fakes = protocol.reply_frame(WALK, 1, 3, 99)  # "B3, +99": the right cell
        if version == 2:  # a v2 fake with the right seq but a wrong CRC, and a v1 fake
            fakes += protocol.v2_reply_frame(env.link._seq, WALK, 1, 3, 99)[:-1] + b"\x00"
        virtual.inject("garbage", command=WALK, data=fakes)
        state, reward, *_ = env.step(Action.RIGHT)
        assert env.label(state) == "B3"
        assert reward == (99.0 if version == 1 else 17.0) == float(
            99 if version == 1 else walks(virtual)[-1].reward)


@pytest.mark.parametrize("version", [1, 2])
def test_a_late_out_of_order_reply_before_the_real_one(virtual, version):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT, protocol=version) as env:
        env.reset()
        env.step(Action.RIGHT)  # A3 → B3
        virtual.inject("late", command=WALK)  # B3's reply again, then B4's
        if version == 1:
            with pytest.raises(ProtocolError):  # the robot's word beats the stale frame
                env.step(Action.DOWN)
        else:
            assert env.step(Action.DOWN)[:2] == (env.state_index("B4"), 20.0)
            assert env.stats.rejected_frames == 1
        assert env.cell(env.reset()[0]) == virtual.firmware.cell == (4, 1)


@pytest.mark.parametrize("fault", [dict(byte=7), dict(byte=6), dict(byte=1, fix_crc=True)],
                         ids=["crc byte", "reward byte", "wrong seq"])
def test_a_damaged_or_misnumbered_walk_reply_is_rejected_and_never_repeated(v2, virtual, fault):
    v2.reset()
    virtual.inject("corrupt", command=WALK, **fault)
    with pytest.raises(ProtocolError, match="rejected.*robot is at x=1, y=3") as error:
        v2.step(Action.RIGHT)
    assert error.value.state.cell == (3, 1) == virtual.firmware.cell
    assert len(walks(virtual)) == 1 and v2.stats.rejected_frames == 1
    assert v2.cell(v2.reset()[0]) == (3, 1)
    assert v2.step(Action.DOWN)[:2] == (v2.state_index("B4"), 20.0)


def test_a_reward_bit_flip_is_caught_in_v2(v2, virtual):
    """v1's documented limit (a flipped reward bit is taken as sent) is closed by the CRC."""
    v2.reset()
    virtual.inject("corrupt", command=WALK, byte=6)  # 17 → 16
    with pytest.raises(ProtocolError):
        v2.step(Action.RIGHT)


def test_a_corrupt_state_reply_is_asked_again_in_v2(v2, virtual):
    virtual.inject("corrupt", command=STATE, byte=5)
    state, _ = v2.reset()
    assert v2.cell(state) == virtual.firmware.cell and v2.stats.retries == 1


def test_a_nak_for_an_impossible_move_names_the_limits(virtual):
    with RobotLink(virtual.url, timeout=TIMEOUT, protocol=2) as link:
        with pytest.raises(ProtocolError, match="impossible move.*did not move"):
            link.walk(Action.LEFT)  # A3: the driver of an env would never send it
        assert link.query_state().cell == (3, 0)


def test_a_nak_is_a_complete_answer_so_the_next_walk_needs_no_quiet_wait(virtual):
    # A NAK has the request's seq and a good CRC: nothing late can follow it, so the link
    # stays clean (before, it was marked failed: the next walk was refused until a state
    # query, and that query first waited a whole timeout for a quiet line).
    with RobotLink(virtual.url, timeout=TIMEOUT, protocol=2) as link:
        with pytest.raises(CommandRefused) as refused:
            link.walk(Action.LEFT)  # A3
        assert refused.value.code == protocol.NAK_IMPOSSIBLE_MOVE
        reply = link.walk(Action.RIGHT)
        assert reply.cell == (3, 1) and link.stats.retries == 0


def test_reconnecting_negotiates_again_and_seq_restarts(v2, virtual):
    v2.reset()
    v2.reconnect()
    assert v2.protocol_version == 2
    v2.reset()
    assert [r.data for r in v2.log if r.direction == "tx"][-1][1] == 0


def test_the_worked_exchange_in_the_docs_is_what_the_code_sends_and_answers():
    import re
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "protocol.md").read_text(encoding="utf-8")
    section = text.split("### A worked exchange (version 2)")[1].split("###")[0]
    rows = re.findall(r"^\| `([0-9A-F ]+)` \| `([0-9A-F ]+)` \| (.*) \|$", section, re.M)
    assert len(rows) == 11
    firmware = Firmware(cl.recorded_robot(), start="A3")
    parser = FrameParser()
    for sent, answer, meaning in rows:
        request, reply = bytes.fromhex(sent), bytes.fromhex(answer)
        if request[0] == protocol.V2_SYNC:
            damaged = "damaged" in meaning
            assert (protocol.crc8(request[1:-1]) == request[-1]) != damaged, sent
        assert reply[0] != protocol.V2_SYNC or protocol.crc8(reply[1:-1]) == reply[-1], answer
        (command,) = parser.feed(request)
        assert firmware.execute(command)[0] == reply, meaning


def test_parse_v2_reply_checks_every_byte():
    good = protocol.v2_reply_frame(3, WALK, 1, 3, -8)
    assert protocol.parse_v2_reply(good, seq=3, expect_type=WALK) == protocol.Reply(WALK, 1, 3,
                                                                                    -8, 3)
    assert protocol.parse_v2_reply(protocol.nak_frame(3, 4)) == Nak(3, 4)
    bad_crc = good[:-1] + bytes([good[-1] ^ 1])
    for frame, says in [(good[1:], "starts with A5"), (good[:-1], "length byte says 3"),
                        (bad_crc, "CRC"), (protocol.v2_reply_frame(3, WALK, 7, 3, 0), "off the")]:
        with pytest.raises(ProtocolError, match=says):
            protocol.parse_v2_reply(frame)
    with pytest.raises(ProtocolError, match="answers request 3, expected 4"):
        protocol.parse_v2_reply(good, seq=4)
