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


@pytest.fixture(scope="module")
def noisy_robot():
    """The lessons' robot (issue 10): the recorded table read with σ 1.5 ticks of encoder noise."""
    return cl.recorded_robot(noise=1.5, seed=0)


def share_best(result):
    return float(result.holds_best().mean())


# --- lesson 01 ---------------------------------------------------------------------------


def test_01_the_reference_model_plans_a_gait_within_5_percent_and_the_cycles_of_exercise_2(robot):
    """The teacher's note: the reasoned model plans A3 → A4 (5.50, within 5 % of 5.75); exercise 2:
    (b) walks farthest in 300 moves although (a) earns more per round."""
    from crawlerlib.lessons.model_check import check_reward_model

    model = cl.GridWorld(5, 5)
    for row in range(5):
        for col in range(5):
            cell = cl.cell_label(row, col)
            if row >= 3:
                model.set_reward(cell, "RIGHT", 15)
                model.set_reward(cell, "LEFT", -10)
                model.set_reward(cell, "UP", -5 - 5 * col)
            if row == 3:
                model.set_reward(cell, "DOWN", 20)
            if row == 2:
                model.set_reward(cell, "DOWN", 10)
    planned = cl.best_gait(model)
    assert planned.cells == ["A3", "A4"] and cycle_reward(robot, planned.cells) == pytest.approx(5.5)
    assert cycle_reward(robot, planned.cells) >= 0.95 * cl.best_gait(robot).reward_per_step
    assert check_reward_model(model)
    cycles = {"a": ["A2", "A3", "B3", "C3", "D3", "E3", "E2", "D2", "C2", "B2"],
              "b": ["A3", "B3", "B4", "A4"], "c": ["A3", "A4"]}
    per_round = {k: cycle_reward(robot, c) * len(c) for k, c in cycles.items()}
    per_step = {k: cycle_reward(robot, c) for k, c in cycles.items()}
    assert max(per_round, key=per_round.get) == "a" and max(per_step, key=per_step.get) == "b"


# --- lesson 02 ---------------------------------------------------------------------------


def test_02_near_sighted_planning_walks_backwards_far_sighted_finds_the_best_gait(robot):
    best = cl.best_gait(robot).reward_per_step
    for gamma in (0.05, 0.5, 0.8):
        assert cl.greedy_cycle(cl.value_iteration(robot, gamma)[1], robot, start="A0").reward_per_step < 0
    for gamma in (0.85, 0.9, 0.95, 0.99):
        assert cl.greedy_cycle(cl.value_iteration(robot, gamma)[1], robot,
                               start="A0").reward_per_step == pytest.approx(best)


# --- lesson 03 ---------------------------------------------------------------------------


def test_03_most_runs_walk_forward_and_many_find_the_best_gait(noisy_robot):
    runs = cl.batch_run(noisy_robot, "q_learning", seeds=SEEDS, steps=2000, alpha=0.5, gamma=0.9,
                        epsilon=0.2)
    gaits = np.array([g.reward_per_step for g in runs.greedy_gaits()])
    assert np.mean(gaits > 0) >= 0.9
    assert 0.25 <= share_best(runs) <= 0.75  # "not all find the best gait in 2000 steps"


def test_03_with_gamma_05_no_run_finds_the_best_gait_and_they_walk_backwards(noisy_robot):
    runs = cl.batch_run(noisy_robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5, gamma=0.5,
                        epsilon=0.2)
    assert share_best(runs) == 0
    assert np.mean([g.reward_per_step < 0 for g in runs.greedy_gaits()]) >= 0.95


def test_03_the_loop_exercise_learns_on_the_noisy_robot_with_the_reference_functions():
    from crawlerlib.lessons.loop_check import reference_learn, reference_walk

    best = cl.best_gait(cl.recorded_robot()).reward_per_step
    walked = []
    for seed in range(20):
        robot = cl.recorded_robot(noise=1.5, seed=seed)
        Q = np.zeros((25, 4))
        reference_learn(robot, Q, 2000, 0.5, 0.9, 0.2, np.random.default_rng(seed))
        walked.append(np.mean(reference_walk(robot, Q, 200)))
    assert np.mean(np.array(walked) > 0) >= 0.8 and max(walked) > 0.8 * best


def test_03_a_saved_q_table_walks_the_same_gait(robot, tmp_path):
    Q = cl.QTable(robot)
    Q.values[:] = finite(cl.value_iteration(robot, 0.9)[1])
    Q.save(tmp_path / "q.npz")
    loaded = cl.QTable.load(tmp_path / "q.npz", env=robot)
    assert cl.greedy_cycle(loaded, robot, start="A0") == cl.greedy_cycle(Q, robot, start="A0")


# --- lesson 04 ---------------------------------------------------------------------------


def test_04_more_exploration_finds_the_best_gait_more_often(noisy_robot):
    runs = cl.batch_run(noisy_robot, "q_learning", seeds=SEEDS, steps=2000, alpha=0.5, gamma=0.9,
                        epsilon=[0.0, 0.1, 0.3, 0.5])
    share = {e: share_best(runs.select(epsilon=e)) for e in (0.0, 0.1, 0.3, 0.5)}
    assert share[0.0] <= 0.02
    assert share[0.0] < share[0.1] < share[0.3] < share[0.5]
    assert share[0.5] >= 0.7
    # "what the robot earns while learning hardly grows beyond ε = 0.1, and at ε = 0.5 it falls"
    late = {e: runs.select(epsilon=e).rewards[:, -100:].mean() for e in (0.1, 0.3, 0.5)}
    assert late[0.3] < late[0.1] + 0.6 and late[0.5] < late[0.1]


def test_04_decaying_epsilon_too_fast_brings_the_problem_back(noisy_robot):
    robot = noisy_robot
    constant = cl.batch_run(robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5,
                            gamma=0.9, epsilon=0.5)
    slow, fast = (cl.batch_run(robot, "q_learning", seeds=SEEDS[:100], steps=2000, alpha=0.5,
                               gamma=0.9, epsilon=0.5, decay="exponential", decay_rate=rate)
                  for rate in (0.001, 0.005))
    assert share_best(fast) < 0.15 < share_best(slow) < share_best(constant)


def test_04_softmax_temperature_is_in_units_of_q(noisy_robot):
    """Lesson 04 §5: with T = 1 Softmax is practically greedy (stuck like ε = 0), T = 50 explores."""
    robot = noisy_robot
    runs = cl.lessons.changing_floors([robot], steps_per_floor=2000, alpha=0.5, temperature=[1.0, 50.0],
                                      seeds=150)
    best = cl.best_gait(robot).reward_per_step
    share, near = {}, {}
    for t in (1.0, 50.0):
        gaits = cl.lessons.subset(runs, runs.temperature == t).final_gaits()
        share[t] = np.mean([g.reward_per_step >= best - 1e-9 for g in gaits])
        near[t] = np.mean([g.reward_per_step >= 0.95 * best for g in gaits])   # within 5 %
    assert share[1.0] <= 0.1 and share[50.0] >= 0.6 and near[50.0] >= 0.8


def test_04_vdbe_small_sigma_keeps_exploring_large_sigma_stops_early():
    """Lesson 04 §6's explanation: on the noisy robot a small σ takes the noise for learning."""
    noisy = cl.recorded_robot(noise=1.5)
    assert cl.lessons.floors.floor_noise(noisy) == 1.5   # changing_floors reads the robot's noise
    runs = cl.lessons.changing_floors([noisy], steps_per_floor=2000, alpha=0.5, epsilon=1.0,
                                      sigma=[0.1, 10.0], seeds=150)
    at_state = runs.epsilons[np.arange(len(runs.states)), runs.states]   # ε where each robot is
    small, large = (at_state[runs.sigma == s].mean() for s in (0.1, 10.0))
    assert small > 0.5 and large < 0.1


def test_04_a_vdbe_robot_explores_less_as_values_settle_and_more_again_on_the_slippery_floor():
    """Lesson 04 §6's demonstration (the recorded robot, slippery from step 1500), other seeds.

    Noise-free, as the lesson's cell is and says why."""
    for seed in (21, 22, 23, 24, 25):
        robot = cl.recorded_robot()
        slippery = cl.lessons.slippery_floor(robot)
        Q = cl.QTable(robot)
        vdbe = cl.VDBE(Q, sigma=1.0, seed=seed)
        agent = cl.Agent(vdbe)
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
        agent.add_observer(vdbe)
        run = cl.Experiment(agent, robot, steps=2000, seed=seed)
        seen = []

        def watch(e, r, seen=seen, vdbe=vdbe, robot=robot, slippery=slippery):
            seen.append(vdbe.epsilon_of(robot.state))
            if len(seen) == 1500:
                robot.rewards[...] = slippery.rewards

        run.add_step_observer(watch)
        run.run()
        assert np.mean(seen[:500]) > np.mean(seen[1000:1500]) + 0.2
        assert np.max(seen[1500:1700]) > np.max(seen[1300:1500]) + 0.2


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


def test_04_a_short_demonstration_lets_the_greedy_robot_find_the_best_gait(noisy_robot):
    """On the noisy robot: most runs, not every one ("a run can still settle in a worse gait")."""
    robot = noisy_robot
    best = cl.best_gait(robot).reward_per_step
    seeds = SEEDS[:100]
    shown = np.array([demonstrated(robot, s, True) for s in seeds])
    alone = np.array([demonstrated(robot, s, False) for s in seeds])
    assert 0.85 <= np.mean(np.isclose(shown, best)) < 1
    assert not np.isclose(alone, best).any()
    # the lesson's helper is this experiment
    for s in seeds[:3]:
        assert cl.lessons.demonstrated(robot, s).reward_per_step == \
            pytest.approx(demonstrated(robot, s, True))
        assert cl.lessons.demonstrated(robot, s, moves=[]).reward_per_step == \
            pytest.approx(demonstrated(robot, s, False))


# --- lesson 05 ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim_learned():
    lab = cl.LAB_SETTINGS
    sim = cl.CrawlerSim(noise=1.5)
    return cl.batch_run(sim, lab["algorithm"], seeds=SEEDS[:40], steps=2000, alpha=lab["alpha"],
                        gamma=lab["gamma"], epsilon=lab["epsilon"], initial=lab["initial"])


def walk_greedily(q, world, start: int, steps: int, seed: int) -> np.ndarray:
    """The rewards of ``steps`` greedy moves over the possible ones (learning off) from ``start``."""
    world.reset(seed=seed, options={"start": world.label(start)})
    values = np.where(world.valid, finite(q), -np.inf)
    state, rewards = start, []
    for _ in range(steps):
        state, reward, *_ = world.step(int(np.argmax(values[state])))
        rewards.append(reward)
    return np.array(rewards)


def test_05_the_simulators_policy_walks_forward_on_the_robot_with_learning_off(sim_learned):
    """On the noisy robot (σ 1.5, as the lesson's virtual robot), set down in the cell where the
    simulator left off (the lesson's robot is in A1, where its seed's table walks forward; from A0
    some tables wander into cells they never learned): 200 greedy moves, the first 20 not counted."""
    noisy = cl.recorded_robot(noise=1.5)
    walked = [walk_greedily(q, noisy, int(s), 200, seed)[20:].mean()
              for q, s, seed in zip(sim_learned.Q, sim_learned.states, SEEDS)]
    assert np.mean(np.array(walked) > 0) >= 0.9


def test_05_learning_on_from_the_simulators_values_beats_scratch(sim_learned):
    from crawlerlib.lessons import race

    lab = cl.LAB_SETTINGS
    noisy = cl.recorded_robot(noise=1.5)
    settings = {"alpha": lab["alpha"], "epsilon": lab["epsilon"]}
    kw = dict(seeds=SEEDS[:40], steps=1000, gamma=lab["gamma"])
    prior = race.prior_entry(noisy, sim_learned.Q, **kw, **settings)
    scratch = race.td_entry(noisy, lab["algorithm"], settings, initial=lab["initial"], **kw)
    best = cl.best_gait(noisy).reward_per_step
    assert prior.rewards.mean() > scratch.rewards.mean() + 0.5
    near = [np.mean(e.gait_rewards[:, -1] >= 0.95 * best - 1e-9) for e in (prior, scratch)]
    assert near[0] > near[1] + 0.2


def slippery_measured(slippery=None):
    """Lesson 05's slippery robot (exact readings unless ``slippery`` says otherwise), measured
    in 600 random moves."""
    slippery = cl.lessons.slippery_floor(cl.recorded_robot()) if slippery is None else slippery
    other = cl.VirtualRobot(slippery, transport="tcp", move_time=0, seed=1).start()
    try:
        robot2 = cl.CrawlerRobot(other.url, baudrate=19200)
        robot2.reset()
        cl.Experiment(cl.Agent(cl.RandomPolicy(seed=0)), robot2, steps=600, seed=0).run()
        measured = robot2.observed_gridworld()
        robot2.close()
    finally:
        other.stop()
    return slippery, measured


def planned_gait(world, on):
    return cl.greedy_cycle(cl.value_iteration(world, gamma=cl.LAB_SETTINGS["gamma"])[1], on, start="A0")


def test_05_the_stored_fit_fits_the_slippery_robot_and_its_plan_walks_forward_there():
    slippery, measured = slippery_measured()
    fitted = cl.lessons.slippery_fit()
    valid = slippery.valid
    error = np.abs(fitted.expected_rewards - measured.expected_rewards)[valid].mean()
    assert error < 5.0                                            # ticks per move
    assert planned_gait(cl.CrawlerSim(), slippery).reward_per_step < 0            # the default sim's plan
    assert planned_gait(fitted, slippery).reward_per_step >= 0.9 * cl.best_gait(slippery).reward_per_step


def test_05_with_encoder_noise_the_slippery_robots_fit_plans_a_backward_gait():
    """Why lesson 05's slippery robot reads without noise: measured with σ 1.5 in the same 600
    random moves, the fit's plan walks backwards there."""
    slippery = cl.lessons.slippery_floor(cl.recorded_robot(noise=1.5))
    _, measured = slippery_measured(slippery)
    fitted = cl.fit_crawler(measured, seed=0).sim
    assert planned_gait(fitted, slippery).reward_per_step < 0


def test_05_fitting_again_gives_a_plan_that_walks_forward_on_the_slippery_robot():
    slippery, measured = slippery_measured()
    fitted = cl.fit_crawler(measured, seed=0).sim
    assert planned_gait(fitted, slippery).reward_per_step > 0


# --- lesson 06 ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def race_entries():
    """Lesson 06's race on other seeds (200–259, tuning on 30–59)."""
    from crawlerlib.lessons import race

    world = cl.recorded_robot(noise=1.5)
    entries = {}
    for algorithm in ("q_learning", "sarsa", "q_lambda", "sarsa_lambda"):
        tuned = race.tune(world, algorithm, seeds=range(30, 60), steps=1000, gamma=0.9, initial=60.0, lam=0.8)
        entries[algorithm] = race.td_entry(world, algorithm, tuned, seeds=range(200, 260), steps=1000,
                                           gamma=0.9, initial=60.0, lam=0.8)
    entries["model-based"] = race.model_based_runs(world, seeds=60, steps=1000, optimistic=60.0, seed=7)
    return world, entries


def test_06_traces_earn_more_and_model_learning_needs_the_fewest_steps(race_entries):
    """'What you have seen': traces speed up learning; a model needs the fewest steps."""
    world, entries = race_entries
    best = cl.best_gait(world).reward_per_step
    earned = {k: e.rewards.mean() for k, e in entries.items()}
    assert earned["q_lambda"] > earned["q_learning"] + 0.3 and earned["sarsa_lambda"] > earned["sarsa"] + 0.3

    def median_hold(e):
        held = [cl.steps_to_hold(row, best) for row in e.gait_rewards]
        return np.median([h for h in held if h is not None])

    assert all(median_hold(entries["model-based"]) < median_hold(e) for k, e in entries.items()
               if k != "model-based")
    assert earned["model-based"] == max(earned.values())


def test_06_without_exploration_sarsa_and_q_learning_are_the_same_algorithm():
    world = cl.recorded_robot(noise=1.5)
    kw = dict(seeds=range(300, 320), steps=500, alpha=1.0, gamma=0.9, epsilon=0.0, initial=60.0)
    q, sarsa = (cl.batch_run(world, a, **kw) for a in ("q_learning", "sarsa"))
    assert np.array_equal(q.rewards, sarsa.rewards)


def test_06_with_exploration_sarsa_earns_less_on_the_crawler():
    world = cl.recorded_robot(noise=1.5)
    kw = dict(seeds=range(400, 460), steps=1000, alpha=1.0, gamma=0.9, epsilon=0.1, initial=60.0)
    q, sarsa = (cl.batch_run(world, a, **kw) for a in ("q_learning", "sarsa"))
    assert q.rewards.mean() > sarsa.rewards.mean() + 0.3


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
