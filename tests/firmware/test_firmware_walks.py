"""The project's driver walks the firmware in simavr: the states and rewards it reports are
the harness's own log of what the body did, and Q-learning finds a forward gait on it."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl

pytestmark = pytest.mark.firmware


def _walk(robot, steps, seed=0):
    rng = np.random.default_rng(seed)
    state, _ = robot.reset()
    seen = []
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(robot.valid[state])))
        after, reward, _, _, info = robot.step(action)
        assert not info["unexpected_state"]
        seen.append((divmod(state, 5), action, divmod(after, 5), reward))
        state = after
    return seen


def test_reset_finds_the_robot_where_the_firmware_powers_on(robot, sim):
    state, _ = robot.reset()
    assert robot.label(state) == "A0" and sim.moves() == []
    sim.wait_until(lambda s: abs(s.pin9_us - 1000) < 3 and abs(s.pin10_us - 1000) < 3,
                   "both servos at 1000 µs (position 0 of the power-on range)")


def test_100_random_walks_agree_with_the_harness_log(robot, sim):
    seen = _walk(robot, 100, seed=1)
    log = [(m.before, m.action, m.after, m.ticks) for m in sim.moves()]
    assert seen == log
    table = sim.table
    assert all(ticks == table[before][action] for before, action, _, ticks in log)
    assert len({(b, a) for b, a, _, _ in log}) > 30  # the walk saw a good part of the grid
    assert any(t != 0 for *_, t in log)


def test_q_learning_with_optimistic_values_finds_a_forward_gait_on_the_firmware(robot, sim):
    def learn(env):
        Q = cl.QTable(env, initial=40)
        agent = cl.Agent(cl.EpsilonGreedy(Q, 0.0, seed=0))
        agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=0.9))
        cl.Experiment(agent, env, steps=300, seed=0).run()
        return Q

    Q = learn(robot)
    world = cl.recorded_robot()
    gait = cl.greedy_cycle(Q, world, start=robot.state)
    assert gait.reward_per_step > 2, str(gait)
    assert len(sim.moves()) == 300
    # The firmware's rewards are the recorded table's: the same run in simulation learns
    # exactly the same table.
    assert np.array_equal(Q.values, learn(world).values)


def test_the_inversion_switch_turns_the_rewards_around(make_robot):
    sim = make_robot(invert=True)
    robot = cl.CrawlerRobot(sim.link, baudrate=19200, timeout=5.0, startup_timeout=10.0)
    try:
        robot.reset()
        rewards = [robot.step(a)[1] for a in (cl.Action.DOWN,) * 3 + (cl.Action.RIGHT,)]
    finally:
        robot.close()
    ticks = [m.ticks for m in sim.moves()]
    assert ticks == [0, 0, 9, 17]  # the body moved forward (A2↓ +9, A3→ +17) ...
    assert rewards == [0, 0, -9, -17]  # ... and the switch made the firmware count it backward


def test_a_reward_beyond_a_signed_byte_saturates(make_robot):
    rewards = np.zeros((5, 5, 4))
    rewards[0, 0, cl.Action.RIGHT] = 300
    rewards[0, 1, cl.Action.LEFT] = -300
    rewards[0, 0, cl.Action.DOWN] = 127
    sim = make_robot(rewards=rewards)
    robot = cl.CrawlerRobot(sim.link, baudrate=19200, timeout=5.0, startup_timeout=10.0)
    try:
        robot.reset()
        got = [robot.step(a)[1] for a in (cl.Action.RIGHT, cl.Action.LEFT, cl.Action.DOWN)]
    finally:
        robot.close()
    assert [m.ticks for m in sim.moves()] == [300, -300, 127]
    assert got == [127, -128, 127]
