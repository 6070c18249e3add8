"""Lesson 06's race: the vectorised model-based learner, the ranking check, the cliff, the bands."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import checks, race


def ping_pong():
    world = cl.GridWorld(1, 3, max_steps=None)
    world.set_reward("A0", "RIGHT", 2.0)
    world.set_reward("B0", "RIGHT", -1.0)
    world.set_reward("B0", "LEFT", 1.0)
    world.set_reward("C0", "LEFT", 0.5)
    return world


def test_the_vectorised_model_based_learner_plans_as_the_library_does():
    """From A0 the greedy planner's path does not depend on ties once B0 is known: compare the plans."""
    world = ping_pong()
    entry = race.model_based_runs(world, seeds=1, steps=30, gamma=0.8, optimistic=10.0, theta=1e-9)
    Q = cl.QTable(world)
    learner = cl.ModelBasedLearner(Q, gamma=0.8, optimistic=10.0, theta=1e-9)
    agent = cl.Agent(cl.Greedy(Q, seed=0))
    agent.add_observer(learner)
    history = cl.Experiment(agent, world, steps=30, seed=0).run()
    assert np.allclose(entry.rewards[0], history.rewards)
    assert np.allclose(np.where(world.valid, entry.Q[0], 0), np.where(world.valid, Q.values, 0), atol=1e-6)


def test_on_the_noise_free_robot_optimism_above_the_true_values_finds_the_best_gait_often():
    robot = cl.recorded_robot()
    entry = race.model_based_runs(robot, seeds=40, steps=600, optimistic=60.0)
    best = cl.best_gait(robot).reward_per_step
    assert np.mean(entry.gait_rewards[:, -1] >= 0.95 * best - 1e-9) >= 0.8
    assert entry.rewards.shape == entry.gait_rewards.shape == (40, 600)


def test_the_lessons_race_table_and_ranking():
    robot = cl.recorded_robot(noise=1.5)
    entries = {"q_learning": race.td_entry(robot, "q_learning", {"alpha": 1.0, "epsilon": 0.0}, seeds=10,
                                           steps=100, initial=60.0),
               "sarsa": race.td_entry(robot, "sarsa", {"alpha": 1.0, "epsilon": 0.0}, seeds=10, steps=100,
                                      initial=60.0)}
    text = race.race_summary(entries, robot)
    assert "α 1, ε 0" in text and text.count("\n") == 3
    assert race.ranking(entries) in ("q_learning = sarsa", "sarsa = q_learning")   # ε = 0: the same


def test_tune_picks_the_setting_that_earns_most():
    robot = cl.recorded_robot(noise=1.5)
    tuned = race.tune(robot, "q_learning", seeds=range(10), steps=200, alphas=(0.05, 1.0),
                      epsilons=(0.0, 0.9), initial=60.0)
    assert tuned == {"alpha": 1.0, "epsilon": 0.0}


def test_band_is_the_mean_with_a_95_percent_interval():
    rewards = np.array([[1.0, 1.0, 1.0, 1.0], [3.0, 3.0, 3.0, 3.0]])
    steps, mean, low, high = race.band(rewards, window=2)
    assert steps.tolist() == [2, 3, 4] and np.allclose(mean, 2.0)
    assert np.allclose(high - mean, 1.96 * np.sqrt(2.0) / np.sqrt(2)) and np.allclose(mean - low, high - mean)


def test_check_ranking(capsys):
    assert race.check_ranking(list(race.RACERS))
    assert capsys.readouterr().out.startswith(checks.PASS)
    assert not race.check_ranking(...)
    assert "not done yet" in capsys.readouterr().out
    assert not race.check_ranking(["sarsa", "sarsa", "q_lambda"])
    out = capsys.readouterr().out
    assert out.startswith(checks.FAIL) and "missing" in out


@pytest.mark.parametrize("seeds", [30])
def test_the_cliff_q_learning_walks_the_edge_sarsa_keeps_away_and_earns_more_while_learning(seeds):
    cliff = race.cliff_world()
    rows, earned = {}, {}
    for algorithm in ("q_learning", "sarsa"):
        runs = cl.batch_run(cliff, algorithm, seeds=range(500, 500 + seeds), steps=3000, alpha=0.5, gamma=1.0,
                            epsilon=0.1)
        rows[algorithm] = [race.greedy_path_row(q, cliff) for q in runs.Q]
        earned[algorithm] = runs.rewards.mean()
    assert rows["q_learning"].count(2) >= 0.9 * seeds        # along the edge
    assert sum(r <= 1 for r in rows["sarsa"]) >= 0.8 * seeds  # away from it
    assert earned["sarsa"] > earned["q_learning"] + 0.3


def test_the_cliff_world():
    cliff = race.cliff_world()
    assert (cliff.rows, cliff.cols) == (4, 12) and cliff.label(cliff.state_index(cliff.start)) == "A3"
    a3 = cliff.state_index("A3")
    assert cliff.expected_rewards[a3, int(cl.Action.RIGHT)] == -100.0
    assert cliff.expected_rewards[a3, int(cl.Action.UP)] == -1.0
    assert cliff.ends()[cliff.state_index("L3")] and cliff.ends()[cliff.state_index("B3")]
