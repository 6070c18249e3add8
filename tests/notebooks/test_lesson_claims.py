"""The claims the lessons make, tested over seeds (more seeds than the lessons show).

Each test names the lesson and the sentence it backs. The settings are the lessons'
settings; the seeds differ from the ones the lessons print, so a claim that only held
for the lesson's seeds fails here. Margins are wide enough that a correct library
passes every time (the batches are seeded, so the outcome is also reproducible).
"""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import cycle_reward, episode_lengths, finite

pytestmark = pytest.mark.slow

SEEDS = list(range(1000, 1200))


@pytest.fixture(scope="module")
def robot():
    return cl.recorded_robot()


def share_best(result):
    return float(result.holds_best().mean())


# --- lesson 01 ---------------------------------------------------------------------------


def test_01_the_simulators_best_gait_walks_backwards_on_the_real_robot(robot):
    sim_best = cl.best_gait(cl.CrawlerSim())
    assert cycle_reward(robot, sim_best.cells) < 0 < sim_best.reward_per_step


def test_01_the_reference_model_gets_the_signs_right_but_plans_a_worse_gait():
    sim = cl.CrawlerSim()
    model = cl.GridWorld(5, 5)
    for row in range(5):
        for col in range(5):
            cell = cl.cell_label(row, col)
            if sim.contact[row, col]:
                for action, reward in (("RIGHT", 20), ("LEFT", -20), ("DOWN", 20), ("UP", -20)):
                    model.set_reward(cell, action, reward)
            elif row + 1 < 5 and sim.contact[row + 1, col]:
                model.set_reward(cell, "DOWN", 5)
    truth, mine, valid = sim.expected_rewards, model.expected_rewards, sim.valid
    assert np.all(np.sign(mine[valid]) == np.sign(truth[valid]))
    planned = cycle_reward(sim, cl.best_gait(model).cells)
    assert 0 < planned < cl.best_gait(sim).reward_per_step


# --- lesson 02 ---------------------------------------------------------------------------


def test_02_near_sighted_planning_walks_backwards_far_sighted_finds_the_best_gait(robot):
    best = cl.best_gait(robot).reward_per_step
    for gamma in (0.05, 0.5, 0.8):
        assert cl.greedy_cycle(cl.value_iteration(robot, gamma)[1], robot, start="A0").reward_per_step < 0
    for gamma in (0.85, 0.9, 0.95, 0.99):
        assert cl.greedy_cycle(cl.value_iteration(robot, gamma)[1], robot,
                               start="A0").reward_per_step == pytest.approx(best)


# --- lesson 03 ---------------------------------------------------------------------------


def test_03_most_runs_walk_forward_and_many_find_the_best_gait(robot):
    runs = cl.batch_run(robot, "q_learning", seeds=SEEDS, steps=2000, alpha=0.5, gamma=0.9,
                        epsilon=0.2)
    gaits = np.array([g.reward_per_step for g in runs.greedy_gaits()])
    assert np.mean(gaits > 0) >= 0.9
    assert 0.25 <= share_best(runs) <= 0.75  # "not all find the best gait in 2000 steps"


def test_03_with_gamma_05_no_run_finds_the_best_gait_and_they_walk_backwards(robot):
    runs = cl.batch_run(robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5, gamma=0.5,
                        epsilon=0.2)
    assert share_best(runs) == 0
    assert np.mean([g.reward_per_step < 0 for g in runs.greedy_gaits()]) >= 0.95


def test_03_alpha_on_the_noisy_simulator_too_small_is_slow_too_large_is_shaky():
    noisy = cl.CrawlerSim(noise=5.0)
    runs = cl.batch_run(noisy, "q_learning", seeds=SEEDS[:100], steps=2000,
                        alpha=[0.05, 0.2, 0.9], gamma=0.9, epsilon=0.2)
    share = {a: share_best(runs.select(alpha=a)) for a in (0.05, 0.2, 0.9)}
    assert share[0.2] > share[0.05] + 0.3 and share[0.2] > share[0.9] + 0.3


def test_03_a_large_alpha_with_noise_leaves_the_best_gait_more_often():
    noisy = cl.CrawlerSim(noise=3.0)
    planned = cl.value_iteration(noisy, gamma=0.9)[1]
    runs = cl.batch_run(noisy, "q_learning", seeds=SEEDS[:100], steps=1000, alpha=[0.05, 0.9],
                        gamma=0.9, epsilon=0.1, Q0=planned, track_gait=True)
    best = cl.best_gait(noisy).reward_per_step
    small, large = runs.select(alpha=0.05), runs.select(alpha=0.9)
    at_best = [np.mean(r.gait_rewards >= best - 1e-9) for r in (small, large)]
    assert at_best[0] > at_best[1] + 0.2
    assert small.rewards.mean() > large.rewards.mean() + 0.2


def test_03_after_tar_to_grass_continued_learning_finds_a_grass_gait():
    tar = cl.CrawlerSim(noise=1.0)
    planned = cl.value_iteration(tar, gamma=0.9)[1]
    grass = cl.CrawlerSim(noise=1.0, surface="grass")
    old = cycle_reward(grass, cl.best_gait(tar).cells)
    assert old < cl.best_gait(grass).reward_per_step          # the old gait is no longer the best
    runs = cl.batch_run(grass, "q_learning", seeds=SEEDS[:50], steps=3000, alpha=0.5, gamma=0.9,
                        epsilon=0.1, Q0=planned)
    assert runs.rewards[:, -1000:].mean() > runs.rewards[:, :500].mean() + 0.5   # it recovers
    gaits = np.array([g.reward_per_step for g in runs.greedy_gaits(grass)])
    assert np.mean(gaits > old + 1e-9) >= 0.7                 # with a better gait than the old one


def test_03_the_scheduled_surface_change_drops_the_reward_at_once():
    tar = cl.CrawlerSim()
    planned = finite(cl.value_iteration(tar, gamma=0.9)[1])
    for seed in (5, 6, 7):
        env = cl.CrawlerSim(noise=1.0, surface_change_at=1000)
        Q = cl.QTable(env)
        Q.values[:] = planned
        agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.1, seed=seed))
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
        rewards = cl.Experiment(agent, env, steps=2000, seed=seed).run().rewards
        assert rewards[:1000].mean() > rewards[1000:1300].mean() + 2


def test_03_a_saved_q_table_walks_the_same_gait(robot, tmp_path):
    Q = cl.QTable(robot)
    Q.values[:] = finite(cl.value_iteration(robot, 0.9)[1])
    Q.save(tmp_path / "q.npz")
    loaded = cl.QTable.load(tmp_path / "q.npz", env=robot)
    assert cl.greedy_cycle(loaded, robot, start="A0") == cl.greedy_cycle(Q, robot, start="A0")


# --- lesson 04 ---------------------------------------------------------------------------


def test_04_more_exploration_finds_the_best_gait_more_often(robot):
    runs = cl.batch_run(robot, "q_learning", seeds=SEEDS, steps=2000, alpha=0.5, gamma=0.9,
                        epsilon=[0.0, 0.1, 0.3, 0.5])
    share = {e: share_best(runs.select(epsilon=e)) for e in (0.0, 0.1, 0.3, 0.5)}
    assert share[0.0] <= 0.02
    assert share[0.0] < share[0.1] < share[0.3] < share[0.5]
    assert share[0.5] >= 0.85
    # "what the robot earns while learning stops growing after ε = 0.1"
    late = {e: runs.select(epsilon=e).rewards[:, -100:].mean() for e in (0.1, 0.5)}
    assert abs(late[0.5] - late[0.1]) < 1.0


def test_04_decaying_epsilon_too_fast_brings_the_problem_back(robot):
    constant = cl.batch_run(robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5,
                            gamma=0.9, epsilon=0.5)
    slow, fast = (cl.batch_run(robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5,
                               gamma=0.9, epsilon=0.5, decay="exponential", decay_rate=rate)
                  for rate in (0.001, 0.005))
    assert share_best(fast) < 0.15 < share_best(slow) < share_best(constant)


def softmax_finds_best(robot, temperature, seeds):
    best = cl.best_gait(robot).reward_per_step
    found = 0
    for seed in seeds:
        Q = cl.QTable(robot)
        agent = cl.Agent(cl.Softmax(Q, temperature=temperature, seed=seed))
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
        cl.Experiment(agent, robot, steps=2000, seed=seed).run()
        found += cl.greedy_cycle(Q, robot).reward_per_step >= best - 1e-9
    return found / len(seeds)


def test_04_softmax_temperature_is_in_units_of_q(robot):
    seeds = SEEDS[:20]
    assert softmax_finds_best(robot, 1.0, seeds) <= 0.1   # practically greedy: stuck
    assert softmax_finds_best(robot, 50.0, seeds) >= 0.8


def demonstrated(robot, seed, demo: bool):
    Q = cl.QTable(robot)
    trainer = cl.HumanTrainer(Q)
    if demo:
        for move in ["DOWN"] * 3 + ["RIGHT", "DOWN", "LEFT", "UP"] * 5:
            trainer.push(move)
    agent = cl.Agent(trainer)
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
    experiment = cl.Experiment(agent, robot, steps=2000, seed=seed)
    experiment.run(trainer.waiting)
    agent.policy = cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed)
    experiment.run()
    return cl.greedy_cycle(Q, robot).reward_per_step


def test_04_a_short_demonstration_lets_the_greedy_robot_find_the_best_gait(robot):
    best = cl.best_gait(robot).reward_per_step
    seeds = SEEDS[:30]
    assert all(demonstrated(robot, s, True) == pytest.approx(best) for s in seeds)
    assert not any(demonstrated(robot, s, False) == pytest.approx(best) for s in seeds)


# --- lesson 05 ---------------------------------------------------------------------------


def test_05_a_simulation_policy_walks_backwards_on_the_robot_and_learning_there_corrects_it(robot):
    sim = cl.CrawlerSim(noise=1.0)
    learned = cl.batch_run(sim, "q_learning", seeds=SEEDS[:40], steps=2000, alpha=0.5, gamma=0.9,
                           epsilon=0.2)
    sim_gaits = learned.greedy_gaits(sim)
    assert np.mean([cycle_reward(robot, g.cells) < 0 for g in sim_gaits]) >= 0.8
    kw = dict(steps=2000, alpha=0.5, gamma=0.9, epsilon=0.2)
    corrected = [cl.batch_run(robot, "q_learning", seeds=[seed], Q0=learned.Q[i], **kw)
                 for i, seed in enumerate(SEEDS[:40])]
    forward = np.mean([r.greedy_gaits()[0].reward_per_step > 0 for r in corrected])
    from_sim = np.mean([share_best(r) for r in corrected])
    from_zero = share_best(cl.batch_run(robot, "q_learning", seeds=SEEDS[:40], **kw))
    assert forward >= 0.9
    assert abs(from_sim - from_zero) <= 0.25   # "hardly a difference"


# --- lesson 06 ---------------------------------------------------------------------------


def test_06_q_learning_beats_sarsa_and_traces_earn_more(robot):
    kw = dict(seeds=SEEDS, steps=2000, alpha=0.5, gamma=0.9, epsilon=0.2, lam=0.8)
    runs = {a: cl.batch_run(robot, a, **kw) for a in ("q_learning", "sarsa", "q_lambda", "sarsa_lambda")}
    assert share_best(runs["q_learning"]) > share_best(runs["sarsa"]) + 0.15
    assert runs["q_lambda"].rewards.mean() > runs["q_learning"].rewards.mean() + 0.3
    assert runs["sarsa_lambda"].rewards.mean() > runs["sarsa"].rewards.mean() + 0.3


def model_based_run(robot, seed, steps):
    Q = cl.QTable(robot)
    agent = cl.Agent(cl.Greedy(Q, seed=seed))
    agent.add_observer(cl.ModelBasedLearner(Q, gamma=0.9, optimistic=100.0))
    tracker = cl.GaitTracker(Q, robot)
    run = cl.Experiment(agent, robot, steps=steps, seed=seed)
    run.add_step_observer(tracker)
    history = run.run()
    return tracker.steps_to_best(), history.rewards


def test_06_model_learning_finds_the_best_gait_in_every_run_within_400_steps_and_keeps_it(robot):
    best = cl.best_gait(robot).reward_per_step
    for seed in SEEDS[:12]:
        to_best, _ = model_based_run(robot, seed, 400)
        assert to_best is not None and to_best <= 250
    for seed in SEEDS[:3]:  # the lesson pads runs after step 400 with the best gait's reward
        to_best, rewards = model_based_run(robot, seed, 2000)
        assert to_best <= 250 and np.allclose(rewards[400:].mean(), best, atol=0.05)


# --- lesson 07 ---------------------------------------------------------------------------


def test_07_the_mountain_car_learns_to_climb_in_a_few_dozen_episodes():
    for seed in (11, 12):
        car = cl.MountainCar()
        Q = cl.LinearQ(cl.TileCoder(car.low, car.high, tilings=8, tiles=8), n_actions=3)
        agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed))
        agent.add_observer(cl.LinearSarsaLambda(Q, alpha=0.5 / 8, lam=0.9))
        experiment = cl.Experiment(agent, car, episodes=50, steps=5000, seed=seed)
        experiment.run()
        steps = [-r for r in experiment.episode_rewards]
        assert steps[0] > 500 and np.mean(steps[-5:]) < 250


def test_07_episode_lengths_count_each_episode():
    history = cl.History()
    history.episode.extend([0, 0, 0, 1, 1, 2])
    assert episode_lengths(history) == [3, 2, 1]
