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


# --- what the table held before is not lost -------------------------------------------------

def _gait_table(world, value=5.0):
    """A table that walks the recorded robot's best gait A3 → B3 → B4 → A4 (as if loaded)."""
    Q = cl.QTable(world)
    for cell, action in (("A3", RIGHT), ("B3", DOWN), ("B4", LEFT), ("A4", UP)):
        Q[world.state_index(cell), action] = value / (1 - 0.9)
    return Q


def test_a_given_table_keeps_guiding_the_untried_moves():
    world = cl.recorded_robot()
    Q = _gait_table(world)
    before = Q.values.copy()
    learner = ModelBasedLearner(Q, gamma=0.9)
    learner.observe(t(world.state_index("A3"), RIGHT, 6.0, world.state_index("B3")))
    untried = learner.visits == 0
    assert np.array_equal(Q.values[untried & world.valid], before[untried & world.valid])
    assert Q.max_value(world.state_index("B3")) == pytest.approx(50.0)
    assert Q[world.state_index("A3"), RIGHT] == pytest.approx(6.0 + 0.9 * 50.0)


def test_a_table_loaded_into_q_after_the_learner_was_made_is_used(tmp_path):
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9)
    learner.observe(t(0, DOWN, 1.0, 5))  # something learned before the load
    _gait_table(world).save(tmp_path / "q.npz")
    Q.values[...] = cl.QTable.load(tmp_path / "q.npz", world).values  # the dashboard's "Load Q"
    learner.observe(t(world.state_index("A3"), RIGHT, 6.0, world.state_index("B3")))
    assert Q.max_value(world.state_index("B3")) == pytest.approx(50.0)
    assert Q.greedy_actions()[world.state_index("B4")] == LEFT


def test_a_resumed_gait_survives_steps_of_model_based_learning(tmp_path):
    world = cl.recorded_robot()
    world.set_start("A3")
    _gait_table(world).save(tmp_path / "q.npz")
    Q = cl.resume_qtable(tmp_path / "q.npz", world)
    agent = cl.Agent(cl.Greedy(Q, seed=0))
    agent.add_observer(ModelBasedLearner(Q, gamma=0.9))
    cl.Experiment(agent, world, steps=40, seed=0).run()
    assert cl.greedy_cycle(Q, world, start="A3").cells == cl.best_gait(world).cells


# --- the model's file -------------------------------------------------------------------------

def _learned(world, steps=150, seed=1):
    Q = cl.QTable(world)
    learner = ModelBasedLearner(Q, gamma=0.9, optimistic=200.0)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.2, seed=seed))
    agent.add_observer(learner)
    cl.Experiment(agent, world, steps=steps, seed=seed).run()
    return Q, learner


def test_the_model_saves_and_loads(tmp_path):
    world = cl.recorded_robot()
    Q, learner = _learned(world)
    Q.save(tmp_path / "q.npz")
    learner.save_model(tmp_path / "m.npz")
    Q2 = cl.QTable.load(tmp_path / "q.npz", world)
    loaded = ModelBasedLearner.load_model(tmp_path / "m.npz", Q2, gamma=0.9)
    for key in ("visits", "mean_reward", "counts", "terminal"):
        assert np.array_equal(getattr(loaded, key), getattr(learner, key)), key
    assert np.allclose(Q2.values, Q.values, atol=1e-4)
    # a fresh table learns the model's knowledge at once
    fresh = cl.QTable(world)
    ModelBasedLearner.load_model(tmp_path / "m.npz", fresh, gamma=0.9)
    tried = learner.visits > 0
    assert np.any(fresh.values[tried] != 0.0)


def _bad_model(path, learner, **changes):
    arrays = {"visits": learner.visits, "mean_reward": learner.mean_reward,
              "counts": learner.counts, "terminal": learner.terminal}
    header = {"format": "crawlerlib.model", "version": 1, "rows": 5, "cols": 5}
    header.update(changes.pop("header", {}))
    arrays.update(changes)
    import json
    np.savez(path, header=np.array(json.dumps(header)), **arrays)


@pytest.mark.parametrize("change, message", [
    ({"header": {"format": "x"}}, "not a crawlerlib model file"),
    ({"header": {"version": 2}}, "model format version 2"),
    ({"header": {"rows": 4}}, "model of a 4 × 5 world"),
    ({"visits": np.zeros((25, 3))}, "visits array does not fit"),
    ({"mean_reward": np.full((25, 4), np.nan)}, "not finite"),
    ({"visits": np.full((25, 4), -1)}, "whole numbers"),
    ({"counts": np.zeros((25, 4, 25))}, "do not add up"),
])
def test_a_damaged_model_file_is_refused(tmp_path, change, message):
    _, learner = _learned(cl.recorded_robot())
    path = tmp_path / "m.npz"
    _bad_model(path, learner, **change)
    with pytest.raises(cl.learning.model_based.ModelFileError, match=message):
        ModelBasedLearner.load_model(path, cl.QTable(cl.recorded_robot()))


def test_a_model_for_other_walls_or_a_corrupt_file_is_refused(tmp_path):
    world = cl.recorded_robot()
    _, learner = _learned(world)
    learner.save_model(tmp_path / "m.npz")
    walled = cl.QTable(world)
    fewer_moves = walled.valid.copy()
    fewer_moves[learner.visits > 0] = False
    walled.valid = fewer_moves
    from crawlerlib.learning.model_based import ModelFileError
    with pytest.raises(ModelFileError, match="other walls/limits"):
        ModelBasedLearner.load_model(tmp_path / "m.npz", walled)
    (tmp_path / "junk.npz").write_bytes(b"\x00\xffnot a zip")
    with pytest.raises(ModelFileError, match=r"not a crawlerlib model file \(save one with") as info:
        ModelBasedLearner.load_model(tmp_path / "junk.npz", cl.QTable(world))
    assert "pickle" not in str(info.value)
    with pytest.raises(FileNotFoundError):
        ModelBasedLearner.load_model(tmp_path / "missing.npz", cl.QTable(world))
