"""ModelBasedLearner: learns rewards and transitions, plans with value iteration into the Q-table."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.model_based import ModelBasedLearner

UP, DOWN, LEFT, RIGHT = cl.Action


def t(s, a, r, s2, terminated=False):
    return Transition(s, a, r, s2, terminated)


def every_move(world):
    """One transition for every possible move of a deterministic world."""
    return [t(s, a, world.expected_rewards[s, a], int(world.successor[s, a]),
              bool(world.terminal.reshape(-1)[world.successor[s, a]]))
            for s in range(world.n_states) for a in range(4) if world.valid[s, a]]


def random_world(seed, rows=2, cols=3, **kwargs):
    rng = np.random.default_rng(seed)
    return cl.GridWorld(rows, cols, rng.integers(-5, 6, (rows, cols, 4)).astype(float), max_steps=None,
                        **kwargs)


def test_after_seeing_every_move_once_the_plan_is_value_iteration():
    world = random_world(0)
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.8, theta=1e-10)
    for transition in every_move(world):
        learner.observe(transition)
    _, planned = cl.value_iteration(world, gamma=0.8, theta=1e-12)
    assert np.allclose(Q.values[world.valid], planned[world.valid], atol=1e-8)
    assert np.all(Q.values[~world.valid] == 0.0)  # impossible moves are left alone


def test_terminal_cells_are_learned_from_terminated_transitions():
    world = random_world(1, terminals=["C1"])
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9, theta=1e-10)
    for transition in every_move(world):
        learner.observe(transition)
    assert list(np.flatnonzero(learner.terminal)) == [world.state_index("C1")]
    _, planned = cl.value_iteration(world, gamma=0.9, theta=1e-12)
    live = world.valid & ~world.terminal.reshape(-1)[:, None]
    assert np.allclose(Q.values[live], planned[live], atol=1e-8)


def test_rewards_are_running_means_and_transitions_are_counted():
    world = cl.GridWorld(1, 3, max_steps=None)
    learner = ModelBasedLearner(cl.QTable(world))
    for reward, s2 in ((1.0, 1), (2.0, 1), (6.0, 2)):  # as if B0 → C0 had once slipped
        learner.observe(t(0, RIGHT, reward, s2))
    assert learner.visits[0, RIGHT] == 3 and learner.mean_reward[0, RIGHT] == pytest.approx(3.0)
    assert list(learner.counts[0, RIGHT]) == [0, 2, 1]
    model = learner.model()
    assert np.allclose(model.probs[0, RIGHT], [0, 2 / 3, 1 / 3, 0])
    assert model.n_states == 4 and model.terminal[3]  # the imaginary end state of untried moves


def test_untried_moves_keep_the_initial_value_or_the_optimistic_one():
    world = cl.GridWorld(2, 2, max_steps=None)
    for optimistic, initial, expected in ((None, 0.0, 0.0), (None, 3.0, 3.0), (50.0, 0.0, 50.0)):
        Q = cl.QTable(world, initial=initial)
        ModelBasedLearner(Q, gamma=0.9, optimistic=optimistic).observe(t(0, RIGHT, 1.0, 1))
        untried = world.valid.copy()
        untried[0, RIGHT] = False
        assert np.allclose(Q.values[untried], expected)
        best_next = max(expected, 0.0) if optimistic is None else expected
        assert Q[0, RIGHT] == pytest.approx(1.0 + 0.9 * best_next)


def test_optimism_drives_the_greedy_agent_to_try_every_move():
    world = random_world(2, rows=3, cols=3)
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9, optimistic=100.0)
    agent = cl.Agent(cl.Greedy(Q, seed=0))
    agent.add_observer(learner)
    cl.Experiment(agent, world, steps=200, seed=0).run()
    assert np.all(learner.visits[world.valid] > 0)


def test_the_td_error_is_measured_before_planning():
    world = cl.GridWorld(1, 3, max_steps=None)
    Q = cl.QTable(world, initial=1.0)
    learner = ModelBasedLearner(Q, gamma=0.5)
    assert learner.observe(t(0, RIGHT, 4.0, 1)) == pytest.approx(4.0 + 0.5 * 1.0 - 1.0)
    before = Q[0, RIGHT]
    assert learner.observe(t(0, RIGHT, 4.0, 1, terminated=True)) == pytest.approx(4.0 - before)


def test_re_planning_is_warm_started():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9, theta=1e-6)
    moves = every_move(world)
    for transition in moves:
        learner.observe(transition)
    learner.observe(moves[0])  # nothing new: the last plan is still right
    assert learner.sweeps == 1


def test_max_sweeps_bounds_one_plan():
    learner = ModelBasedLearner(cl.QTable(cl.recorded_robot()), gamma=0.99, theta=1e-12, max_sweeps=3)
    learner.observe(t(0, DOWN, 5.0, 5))
    learner.observe(t(5, UP, 5.0, 0))  # a loop: its values grow for many sweeps
    assert learner.sweeps == 3


def test_gamma_may_change_between_steps():
    world = random_world(3)
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9, theta=1e-10)
    moves = every_move(world)
    for transition in moves:
        learner.observe(transition)
    learner.gamma = 0.5
    learner.observe(moves[0])
    _, planned = cl.value_iteration(world, gamma=0.5, theta=1e-12)
    assert np.allclose(Q.values[world.valid], planned[world.valid], atol=1e-8)


def test_the_learned_model_of_a_slippery_world_approaches_the_true_one():
    world = random_world(4, slip=0.4)
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.8, max_sweeps=1)  # the model is what we test here
    agent = cl.Agent(cl.RandomPolicy(seed=4))
    agent.add_observer(learner)
    cl.Experiment(agent, world, steps=3000, seed=4).run()
    true = world.model()
    learned = learner.model()
    for s in range(world.n_states):
        for a in np.flatnonzero(world.valid[s]):
            p = np.zeros(world.n_states)
            np.add.at(p, true.next_states[s, a], true.probs[s, a])
            assert np.abs(learned.probs[s, a, :-1] - p).max() < 0.2
            assert learned.rewards[s, a] == pytest.approx(true.rewards[s, a], abs=2.5)


def test_it_learns_the_recorded_robot_s_best_gait_quickly():
    world = cl.recorded_robot()
    held = []
    for seed in range(5):
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, 0.0, seed=seed))
        agent.add_observer(ModelBasedLearner(Q, gamma=0.9, optimistic=200.0))
        experiment = cl.Experiment(agent, world, steps=200, seed=seed)
        tracker = cl.GaitTracker(Q, world)
        experiment.add_step_observer(tracker)
        experiment.run()
        held.append(tracker.steps_to_best())
    assert all(h is not None and h <= 150 for h in held), held


@pytest.mark.parametrize("kwargs, message", [
    ({"gamma": 1.0}, r"gamma must be in \[0, 1\), got 1.0"),
    ({"gamma": "0.9"}, "gamma must be a number"),
    ({"optimistic": float("nan")}, "optimistic must be a number"),
    ({"optimistic": float("inf")}, "optimistic must be a finite number"),
    ({"theta": 0}, "theta must be greater than 0"),
    ({"max_sweeps": 0}, "max_sweeps must be at least 1"),
])
def test_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ModelBasedLearner(cl.QTable(cl.recorded_robot()), **kwargs)


def test_repr_and_observer_contract():
    learner = ModelBasedLearner(cl.QTable(cl.recorded_robot()), optimistic=10)
    assert repr(learner) == "ModelBasedLearner(gamma=0.9, optimistic=10.0)"
    assert learner.needs_next_action is False
    learner.begin_episode()
    cl.Agent(cl.RandomPolicy()).add_observer(learner)
