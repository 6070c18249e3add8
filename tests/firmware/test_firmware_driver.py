"""The project's driver on the firmware in simavr: protocol v2 and "auto", servo setup, and
the driver coming through the faults the firmware sees (garbage, a torn frame, NAKs)."""

from __future__ import annotations

import numpy as np
import pytest
import serial

import crawlerlib as cl
from crawlerlib.robot import protocol as wire
from crawlerlib.robot.errors import RobotError

pytestmark = pytest.mark.firmware


def _driver(sim, **options):
    # After a fault (a NAK too) the driver waits for the line to be quiet for `timeout`:
    # 2 s keeps that short and is still ~80 times a walk's round trip here.
    return cl.CrawlerRobot(sim.link, baudrate=19200, timeout=2.0, startup_timeout=10.0,
                           hello_timeout=2.0, **options)


def _random_walk(robot, steps, seed):
    rng = np.random.default_rng(seed)
    state, _ = robot.reset()
    seen = []
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(robot.valid[state])))
        after, reward, _, _, _ = robot.step(action)
        seen.append((divmod(state, 5), action, divmod(after, 5), reward))
        state = after
    return seen


def _log(sim):
    return [(m.before, m.action, m.after, m.ticks) for m in sim.moves()]


@pytest.mark.parametrize("choice", [2, "auto"])
def test_the_driver_speaks_v2_with_the_firmware(sim, choice):
    with _driver(sim, protocol=choice) as robot:
        assert robot.protocol_version == 2
        seen = _random_walk(robot, 40, seed=2)
        assert any(record.data[:1] == b"\xa5" for record in robot.log if record.direction == "tx")
    assert seen == _log(sim)


def test_the_driver_comes_through_garbage_and_a_torn_frame(sim):
    rng = np.random.default_rng(3)
    with serial.Serial(sim.link, 19200, timeout=5.0) as line:
        # v2 noise (NAKs come back) and a torn v2 walk, still waiting when the driver starts
        noise = bytes(b for b in rng.integers(0, 256, 300) if b not in (0x1B, 0x1E, 0x20, 0x30))
        line.write(b"\xa5" + noise[:200] + b"\xa5" + noise[200:] + wire.v2_frame(9, 0x1B, b"\x01")[:4])
        with _driver(sim, protocol=2) as robot:
            seen = _random_walk(robot, 20, seed=4)
    assert seen == _log(sim)


def _widths(sim, pins):
    return sim.wait_until(lambda s: all(abs(getattr(s, f"pin{p}_us") - us) < 3 for p, us in pins.items()),
                          f"pulse widths {pins}")


@pytest.mark.parametrize("choice", [1, 2])
def test_servo_setup_sets_the_pulse_widths_of_both_joints(sim, choice):
    with _driver(sim, protocol=choice) as robot:
        robot.reset()
        for action in (cl.Action.RIGHT, cl.Action.RIGHT, cl.Action.DOWN):  # to C1
            robot.step(action)
        _widths(sim, {9: 1500, 10: 1250})  # the power-on range 1000-2000 µs on both
        sim.setup(9, 1200, 1800, 10, 1100, 1900)  # the body's side of the calibration
        reply = robot.set_servo_position(9, 1200, 1800, 10, 1100, 1900)
        assert (reply.x, reply.y, reply.reward) == (2, 1, 0)
        _widths(sim, {9: 1200 + 2 * 150, 10: 1100 + 200})
        robot.step(cl.Action.RIGHT)
        robot.step(cl.Action.DOWN)  # to D2
        _widths(sim, {9: 1200 + 3 * 150, 10: 1100 + 2 * 200})

        sim.setup(10, 1000, 2000, 9, 1000, 2000)  # the joints on the other outputs
        robot.set_servo_position(10, 1000, 2000, 9, 1000, 2000)
        _widths(sim, {10: 1750, 9: 1500})
        robot.step(cl.Action.LEFT)  # to C2
        _widths(sim, {10: 1500, 9: 1500})
        assert robot.state == robot.state_index("C2")
    assert [m.after for m in sim.moves()] == [(0, 1), (0, 2), (1, 2), (1, 3), (2, 3), (2, 2)]


OUT_OF_RANGE = [
    (2, 100, 116, 6, 100, 116),      # the Teachingbox's numbers: no such outputs or widths
    (9, 400, 2000, 10, 1000, 2000),  # below 500 µs
    (9, 1000, 2600, 10, 1000, 2000),  # above 2500 µs
    (9, 1500, 1500, 10, 1000, 2000),  # no range at all
    (9, 1000, 2000, 9, 1000, 2000),  # both joints on one output
]


def test_a_servo_setup_out_of_range_changes_nothing(sim):
    with _driver(sim) as robot:  # v1: the unchanged state, reward 0
        robot.reset()
        for values in OUT_OF_RANGE:
            reply = robot.set_servo_position(*values)
            assert (reply.x, reply.y, reply.reward) == (0, 0, 0), values
    for values in OUT_OF_RANGE:  # v2: a NAK "not done" for each (a new link each time: after
        with _driver(sim, protocol=2) as robot:  # a fault the driver waits `timeout` for quiet)
            robot.reset()
            with pytest.raises(RobotError, match="NAK 0x04"):
                robot.set_servo_position(*values)
    with _driver(sim, protocol=2) as robot:
        robot.reset()
        robot.step(cl.Action.DOWN)  # the old calibration still holds
    _widths(sim, {9: 1000, 10: 1250})
    assert [m.after for m in sim.moves()] == [(1, 0)]


def test_the_calibration_survives_a_power_cycle(make_robot, tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    calibration = (9, 1200, 1800, 10, 1100, 1900)
    first = make_robot(eeprom=eeprom)
    with _driver(first) as robot:
        first.setup(*calibration)
        robot.set_servo_position(*calibration)
    first.close()  # the board is switched off; the harness saves the EEPROM
    again = make_robot(eeprom=eeprom, setup=calibration)
    _widths(again, {9: 1200, 10: 1100})  # A0 under the stored calibration, from power-on
    with _driver(again) as robot:
        robot.reset()
        robot.step(cl.Action.DOWN)
    _widths(again, {9: 1200, 10: 1300})
    assert [m.after for m in again.moves()] == [(1, 0)]
    fresh = make_robot()  # a board that was never calibrated starts at the defaults
    _widths(fresh, {9: 1000, 10: 1000})
