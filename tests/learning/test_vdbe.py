"""VDBE and VDBE-Softmax: ε(s) follows the size of recent value changes (Tokic 2010; Tokic & Palm 2011)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.vdbe import VDBE, VDBESoftmax, _pull


def learner_and_vdbe(env, policy_cls=VDBE, *, learner_first=True, seed=0, **kwargs):
    Q = cl.QTable(env)
    vdbe = policy_cls(Q, seed=seed, **kwargs)
    agent = cl.Agent(vdbe)
    learner = cl.QLearning(Q, alpha=0.5, gamma=0.9)
    for observer in ([learner, vdbe] if learner_first else [vdbe, learner]):
        agent.add_observer(observer)
    return Q, vdbe, agent


def epsilon_history(env, vdbe, agent, steps, seed):
    seen = []
    experiment = cl.Experiment(agent, env, steps=steps, seed=seed)
    experiment.add_step_observer(lambda e, record: seen.append(vdbe.epsilons.copy()))
    history = experiment.run()
    at_state = np.array([seen[t][s] for t, s in enumerate(history.state)])
    return np.array(seen), at_state


def test_the_pull_is_the_papers_function():
    assert _pull(0.0, 1.0) == 0.0
    e = math.exp(-1.0)
    assert math.isclose(_pull(1.0, 1.0), (1 - e) / (1 + e))
    assert math.isclose(_pull(-1.0, 1.0), _pull(1.0, 1.0))
    assert _pull(2.0, 1.0) > _pull(1.0, 1.0) > _pull(1.0, 2.0) > 0
    assert _pull(30.0, 1.0) < 1.0 and _pull(1e6, 1.0) <= 1.0


def test_one_step_moves_epsilon_by_delta_towards_the_pull():
    world = cl.GridWorld(1, 2, max_steps=None)
    world.set_reward("A0", "RIGHT", 4.0)
    Q = cl.QTable(world)
    vdbe = VDBE(Q, sigma=2.0, epsilon=0.5)
    assert vdbe.delta == 0.25 and vdbe.epsilons.tolist() == [0.5, 0.5]
    t = Transition(0, int(cl.Action.RIGHT), 4.0, 1)
    vdbe.observe(t)
    cl.QLearning(Q, alpha=0.5, gamma=0.9).observe(t)   # the learner after VDBE: order does not matter
    vdbe.after_step()
    assert math.isclose(vdbe.epsilons[0], 0.25 * _pull(2.0, 2.0) + 0.75 * 0.5)
    assert vdbe.epsilons[1] == 0.5                      # other states keep theirs
    vdbe.after_step()                                    # no new move: nothing changes
    assert math.isclose(vdbe.epsilons[0], 0.25 * _pull(2.0, 2.0) + 0.75 * 0.5)


def grass_of(world):
    """Another ground for the recorded robot: every stroke earns less and lifting costs more
    (a fixed table, so this test does not depend on the simulator's calibration)."""
    other = world.copy()
    other.rewards[...] = np.where(world.rewards > 0, 0.5 * world.rewards, 1.5 * world.rewards)
    return other


@pytest.mark.parametrize("seed", range(5))
def test_epsilon_falls_where_values_settle_and_rises_after_the_surface_change(seed):
    robot = cl.recorded_robot()
    grass = grass_of(robot).rewards.copy()
    _, vdbe, agent = learner_and_vdbe(robot, sigma=1.0, seed=seed)
    experiment = cl.Experiment(agent, robot, steps=4500, seed=seed)
    seen = []

    def watch(e, record):
        seen.append(vdbe.epsilon_of(robot.state))
        if len(seen) == 3000:
            robot.rewards[...] = grass           # the ground changes under the robot

    experiment.add_step_observer(watch)
    experiment.run()
    at_state = np.array(seen)
    assert at_state[:50].mean() > 0.5                    # at first it explores
    assert at_state[2800:3000].max() < 0.01              # settled: it has stopped exploring
    assert at_state[3000:3300].max() > 0.5               # the new ground moves the values: explores again


def test_the_learner_may_come_before_or_after_it():
    runs = []
    for first in (True, False):
        env = cl.recorded_robot(noise=1.0, seed=3)
        _, vdbe, agent = learner_and_vdbe(env, learner_first=first, seed=3)
        runs.append(epsilon_history(env, vdbe, agent, 500, 3)[0])
    assert np.array_equal(*runs)


def test_probabilities_match_what_it_selects():
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    Q.values[15] = [1.0, 3.0, 0.0, 2.0]
    for cls, kwargs in ((VDBE, {}), (VDBESoftmax, {"temperature": 1.0})):
        policy = cls(Q, epsilon=0.6, seed=1, **kwargs)
        mask = env.action_mask(15)
        p = policy.probabilities(15, mask)
        assert math.isclose(p.sum(), 1.0) and np.all(p[mask == 0] == 0)
        draws = np.bincount([policy.select(15, mask) for _ in range(4000)], minlength=4) / 4000
        assert np.allclose(draws, p, atol=0.03), (cls, draws, p)


def test_softmax_explores_by_value():
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    Q.values[15] = [0.0, 4.0, 0.0, 2.0]
    mask = env.action_mask(15)                           # A3: UP, DOWN, RIGHT possible
    p = VDBESoftmax(Q, epsilon=1.0, temperature=2.0).probabilities(15, mask)
    z = np.exp(np.array([0.0, 4.0, 2.0]) / 2.0)
    assert np.allclose(p[[0, 1, 3]], z / z.sum()) and p[2] == 0


@pytest.mark.parametrize("kwargs, words", [
    (dict(sigma=0), "sigma"), (dict(sigma=-1), "sigma"), (dict(delta=0), "delta"),
    (dict(delta=1.5), "delta"), (dict(epsilon=2), "epsilon"), (dict(seed=-1), "seed"),
])
def test_settings_are_checked_by_name(kwargs, words):
    with pytest.raises(ValueError, match=words):
        VDBE(cl.QTable(cl.recorded_robot()), **kwargs)
    with pytest.raises(ValueError, match="temperature"):
        VDBESoftmax(cl.QTable(cl.recorded_robot()), temperature=0)


def test_it_needs_a_q_table():
    with pytest.raises(ValueError, match="QTable"):
        VDBE(None)
    with pytest.raises(ValueError, match="one ε per state"):
        VDBE(cl.LinearQ(cl.TileCoder([0.0], [1.0], tilings=2, tiles=4), n_actions=4))
