"""batch_run: the same learning as the single-agent classes, for many runs at once."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.batch import ALGORITHMS, BatchResult, _EpsilonSchedule, batch_run

LEARNERS = {"q_learning": cl.QLearning, "sarsa": cl.Sarsa, "expected_sarsa": cl.ExpectedSarsa,
            "q_lambda": cl.QLambda, "sarsa_lambda": cl.SarsaLambda}


def single_run(world, algorithm, seed, steps, *, alpha, gamma, epsilon, Q0=None, lam=0.8,
               episode_steps=None, tracker=False):
    """One run with cl.Agent + cl.EpsilonGreedy + the learner + cl.Experiment."""
    Q = cl.QTable(world)
    if Q0 is not None:
        Q.values[...] = Q0
    policy = cl.EpsilonGreedy(Q, epsilon, seed=seed)
    agent = cl.Agent(policy)
    kwargs = {"lam": lam} if "lambda" in algorithm else {}
    if algorithm == "expected_sarsa":
        agent.add_observer(cl.ExpectedSarsa(Q, policy, alpha, gamma))
    else:
        agent.add_observer(LEARNERS[algorithm](Q, alpha=alpha, gamma=gamma, **kwargs))
    experiment = cl.Experiment(agent, world, episodes=10**6, steps=episode_steps or 10**9, seed=seed)
    gaits = cl.GaitTracker(Q, world)
    if tracker:
        experiment.add_step_observer(gaits)
    history = experiment.run(max_steps=steps)
    return Q, history, gaits


def agree(a, b):
    """Two samples' means agree within 4 standard errors."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    se = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return abs(a.mean() - b.mean()) <= 4 * se + 1e-12, (a.mean(), b.mean(), se)


def random_table(world, seed):
    """Distinct values everywhere, so greedy choices never tie."""
    return np.random.default_rng(seed).uniform(0, 10, (world.n_states, 4))


def terminal_world():
    rng = np.random.default_rng(4)
    return cl.GridWorld(3, 4, rng.integers(-3, 4, (3, 4, 4)).astype(float), terminals=["D2", "B1"],
                        max_steps=None)


# --- exactly the same updates -------------------------------------------------------------


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
@pytest.mark.parametrize("make_world, episode_steps", [(cl.recorded_robot, None), (terminal_world, 7)])
def test_without_exploration_a_run_is_exactly_the_single_agent(algorithm, make_world, episode_steps):
    """ε = 0 and a starting table without ties leave nothing to chance: same steps, same table."""
    world = make_world()
    Q0 = random_table(world, 1)
    kwargs = dict(alpha=0.3, gamma=0.9, epsilon=0.0, lam=0.7)
    Q, history, tracker = single_run(world, algorithm, 0, 250, Q0=Q0, episode_steps=episode_steps,
                                     tracker=True, **kwargs)
    result = batch_run(world, algorithm, seeds=[0, 1], steps=250, Q0=Q0, episode_steps=episode_steps,
                       track_gait=True, **kwargs)
    assert np.allclose(result.rewards[0], history.rewards)
    assert np.allclose(result.Q[0][world.valid], Q.values[world.valid], atol=1e-12)
    assert np.allclose(result.gait_rewards[0], tracker.series)
    assert result.states[0] == history.next_state[-1] or history.terminated[-1]


# --- statistically the same learning ------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["q_learning", "sarsa", "expected_sarsa", "sarsa_lambda"])
def test_learning_curves_match_the_single_agent_on_the_recorded_robot(algorithm):
    world = cl.recorded_robot()
    kwargs = dict(alpha=1.0, gamma=0.9, epsilon=0.2)
    singles = [single_run(world, algorithm, seed, 600, **kwargs) for seed in range(40)]
    result = batch_run(world, algorithm, seeds=400, steps=600, **kwargs)
    for window in (slice(0, 100), slice(0, 600), slice(500, 600)):
        ok, numbers = agree([h.rewards[window].mean() for _, h, _ in singles],
                            result.rewards[:, window].mean(axis=1))
        assert ok, (window, numbers)
    single_best = [cl.greedy_cycle(Q, world, start=h.next_state[-1]).reward_per_step == 5.75
                   for Q, h, _ in singles]
    ok, numbers = agree(single_best, result.holds_best())
    assert ok, numbers


def test_learning_curves_match_the_single_agent_on_a_slippery_world():
    rng = np.random.default_rng(2)
    world = cl.GridWorld(4, 4, rng.integers(-5, 6, (4, 4, 4)).astype(float), slip=0.3, max_steps=None)
    kwargs = dict(alpha=0.5, gamma=0.9, epsilon=0.1)
    singles = [single_run(world, "q_learning", seed, 500, **kwargs) for seed in range(40)]
    result = batch_run(world, "q_learning", seeds=400, steps=500, **kwargs)
    for window in (slice(0, 50), slice(0, 500), slice(400, 500)):
        ok, numbers = agree([h.rewards[window].mean() for _, h, _ in singles],
                            result.rewards[:, window].mean(axis=1))
        assert ok, (window, numbers)
    best = cl.best_gait(world).reward_per_step
    ok, numbers = agree([cl.greedy_cycle(Q, world, start=h.next_state[-1]).reward_per_step >= best - 1e-9
                         for Q, h, _ in singles], result.holds_best())
    assert ok, numbers


def test_the_epsilon_greedy_choice_matches_its_probabilities():
    world = cl.recorded_robot()  # in A0 only DOWN and RIGHT are possible
    Q0 = random_table(world, 0)
    result = batch_run(world, seeds=4000, steps=1, epsilon=0.4, alpha=0.01, Q0=Q0)
    greedy = cl.Action.RIGHT if Q0[0, cl.Action.RIGHT] > Q0[0, cl.Action.DOWN] else cl.Action.DOWN
    went_greedy = np.mean(result.states == world.successor[0, greedy])
    expected = 0.6 + 0.4 / 2  # greedy, or exploring and drawing the greedy move
    assert abs(went_greedy - expected) < 4 * np.sqrt(expected * (1 - expected) / 4000)


def test_ties_are_broken_at_random():
    world = cl.recorded_robot()  # A0: DOWN and RIGHT tie at 0
    result = batch_run(world, seeds=4000, steps=1, epsilon=0.0)
    assert abs(np.mean(result.states == world.state_index("B0")) - 0.5) < 0.04


@pytest.mark.parametrize("decay, kwargs", [
    ("constant", {}), ("exponential", {"rate": 0.05, "minimum": 0.02}),
    ("linear", {"steps": 30, "minimum": 0.05}), ("linear", {"steps": 30, "minimum": 0.3}),
    ("exponential", {"rate": 0.05, "minimum": 0.25}),
])
def test_the_epsilon_schedule_is_epsilon_greedy_s(decay, kwargs):
    settings = {"rate": 0.01, "steps": 1000, "minimum": 0.0, **kwargs}
    schedule = _EpsilonSchedule(decay, settings["rate"], settings["steps"], settings["minimum"])
    policy = cl.EpsilonGreedy(cl.QTable(cl.recorded_robot()), 0.3, decay=decay, decay_rate=settings["rate"],
                              decay_steps=settings["steps"], min_epsilon=settings["minimum"])
    for t in range(60):
        assert schedule.at(np.array([0.3]), t)[0] == pytest.approx(policy.epsilon, abs=1e-12)
        policy.after_step()


@pytest.mark.parametrize("epsilon", [0.1, [0.3, 0.1]])
def test_a_minimum_above_epsilon_is_refused_as_by_epsilon_greedy(epsilon):
    with pytest.raises(ValueError, match=r"min_epsilon \(0.2\) must not be above epsilon \(0.1\)"):
        batch_run(cl.recorded_robot(), seeds=2, steps=5, epsilon=epsilon, decay="linear",
                  min_epsilon=0.2)
    with pytest.raises(ValueError, match="must not be above epsilon"):
        cl.EpsilonGreedy(cl.QTable(cl.recorded_robot()), 0.1, min_epsilon=0.2)


@pytest.mark.parametrize("decay, settings", [("linear", {"decay_steps": 150}),
                                             ("exponential", {"decay_rate": 0.02})])
def test_decaying_epsilon_matches_the_single_agent(decay, settings):
    world = cl.recorded_robot()
    kwargs = dict(alpha=1.0, gamma=0.9, epsilon=1.0)
    singles = []
    for seed in range(30):
        Q = cl.QTable(world)
        policy = cl.EpsilonGreedy(Q, 1.0, decay=decay, min_epsilon=0.05, seed=seed, **settings)
        agent = cl.Agent(policy)
        agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=0.9))
        singles.append(cl.Experiment(agent, world, steps=300, seed=seed).run().rewards)
    result = batch_run(world, seeds=300, steps=300, decay=decay, min_epsilon=0.05, **settings, **kwargs)
    for window in (slice(0, 50), slice(250, 300)):
        ok, numbers = agree([r[window].mean() for r in singles], result.rewards[:, window].mean(axis=1))
        assert ok, (window, numbers)


# --- the grid of parameters and the result ------------------------------------------------


def test_lists_make_a_grid_of_every_combination_times_every_seed():
    result = batch_run(cl.recorded_robot(), seeds=[3, 5], steps=10, alpha=[0.1, 0.5], gamma=[0.5, 0.9, 0.99],
                       epsilon=0.2)
    assert result.runs == 12 and result.rewards.shape == (12, 10) and result.Q.shape == (12, 25, 4)
    assert result.params[0] == {"seed": 3, "alpha": 0.1, "gamma": 0.5, "epsilon": 0.2, "initial": 0.0}
    assert {(p["alpha"], p["gamma"], p["seed"]) for p in result.params} == {
        (a, g, s) for a in (0.1, 0.5) for g in (0.5, 0.9, 0.99) for s in (3, 5)}
    chosen = result.select(alpha=0.5, gamma=0.9)
    assert chosen.runs == 2 and all(p["alpha"] == 0.5 and p["gamma"] == 0.9 for p in chosen.params)
    assert np.array_equal(chosen.rewards, result.rewards[[8, 9]])
    assert list(result.param("seed")[:4]) == [3, 5, 3, 5]
    assert result.algorithm == "q_learning"


def test_lambda_appears_in_the_parameters_of_the_lambda_learners_only():
    assert "lam" in batch_run(cl.recorded_robot(), "sarsa_lambda", seeds=1, steps=2, lam=[0, 0.5]).params[1]
    assert "lam" not in batch_run(cl.recorded_robot(), "sarsa", seeds=1, steps=2).params[0]


def test_initial_values_fill_the_table():
    result = batch_run(cl.recorded_robot(), seeds=1, steps=1, initial=[0.0, 7.5], alpha=0.01)
    assert np.count_nonzero(result.Q[1] != 7.5) == 1 and np.count_nonzero(result.Q[0]) <= 1


def test_mean_curve():
    result = batch_run(cl.recorded_robot(), seeds=5, steps=20, epsilon=0.5)
    assert np.allclose(result.mean_curve(), result.rewards.mean(axis=0))
    smooth = result.mean_curve(window=5)
    assert len(smooth) == 16 and smooth[0] == pytest.approx(result.rewards[:, :5].mean())
    with pytest.raises(ValueError, match="window must be between 1 and 20"):
        result.mean_curve(window=21)


def test_seeded_batches_repeat_exactly():
    world = cl.GridWorld(3, 3, np.random.default_rng(0).normal(size=(3, 3, 4)), slip=0.2, max_steps=None)
    a = batch_run(world, "sarsa", seeds=[1, 2, 3], steps=50)
    b = batch_run(world, "sarsa", seeds=[1, 2, 3], steps=50)
    c = batch_run(world, "sarsa", seeds=[4, 5, 6], steps=50)
    assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.Q, b.Q)
    assert not np.array_equal(a.rewards, c.rewards)


def test_runs_restart_after_episode_steps():
    world = cl.GridWorld(1, 4, np.zeros((1, 4, 4)), max_steps=None)  # no terminal cells
    # 40 = 10 episodes of 4 steps: every run has just been sent back to A0
    assert np.all(batch_run(world, seeds=50, steps=40, epsilon=1.0, episode_steps=4).states == 0)
    # one step into the 11th episode: A0's only move is RIGHT
    assert np.all(batch_run(world, seeds=50, steps=41, epsilon=1.0, episode_steps=4).states == 1)
    # without the limit the random walks are spread out (after an even number of steps: A0 or C0)
    spread = batch_run(world, seeds=50, steps=40, epsilon=1.0).states
    assert set(spread) == {0, 2}


def test_a_terminal_cell_is_never_an_end_state():
    world = cl.GridWorld(1, 3, np.zeros((1, 3, 4)), terminals=["C0"], max_steps=None)
    ends = np.concatenate([batch_run(world, seeds=30, steps=steps, epsilon=1.0).states
                           for steps in range(1, 13)])
    assert not np.any(ends == 2)  # reaching C0 restarts the run in A0 at once
    assert set(ends) == {0, 1}
    # a run that always moves right reaches C0 after 2 steps and restarts in A0
    right = np.zeros((3, 4))
    right[:, cl.Action.RIGHT] = 1.0
    result = batch_run(world, seeds=1, steps=5, epsilon=0.0, alpha=0.01, Q0=right)
    assert result.states[0] == 1  # A0 → B0 → C0 | A0 → B0 → C0 | A0 → B0


def test_gait_tracking_and_steps_to_best():
    world = cl.recorded_robot()
    _, planned = cl.value_iteration(world, 0.9)
    result = batch_run(world, seeds=4, steps=30, epsilon=0.0, alpha=0.01, Q0=planned, track_gait=True)
    assert np.all(result.gait_rewards[:, 5:] == 5.75)
    assert list(result.steps_to_best()) == [1.0] * 4
    assert all(result.holds_best())
    untracked = batch_run(world, seeds=2, steps=3)
    with pytest.raises(ValueError, match="track_gait=True"):
        untracked.steps_to_best()
    assert list(batch_run(world, seeds=2, steps=3, track_gait=True).steps_to_best()) == [np.inf] * 2


def test_gait_tracking_with_terminal_cells():
    world = terminal_world()
    result = batch_run(world, seeds=3, steps=40, epsilon=0.3, track_gait=True, episode_steps=10)
    last = [cl.greedy_cycle(q, world, start=int(s)).reward_per_step
            for q, s in zip(result.Q, result.states)]
    assert isinstance(result, BatchResult) and result.gait_rewards.shape == (3, 40)
    assert np.all(np.isfinite(result.gait_rewards)) and len(last) == 3


def test_batches_run_on_the_crawler_simulator():
    sim = cl.CrawlerSim(noise=1.0, seed=0)
    result = batch_run(sim, seeds=5, steps=50, alpha=0.5)
    assert result.rewards.shape == (5, 50) and np.any(result.rewards % 1 != 0)  # noisy ticks
    assert len(result.greedy_gaits()) == 5


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    ({"algorithm": "td_zero"}, "algorithm must be one of 'q_learning', 'sarsa'"),
    ({"seeds": 0}, r"seeds must be (at least 1|between 1 and \d+), got 0"),
    ({"seeds": []}, "seeds must be a number of runs"),
    ({"seeds": "12"}, "seeds must be a number of runs"),
    ({"seeds": [1, -2]}, "seed must be at least 0, got -2"),
    ({"seeds": 2.0}, "seeds must be a number of runs"),
    ({"steps": 0}, "steps must be at least 1, got 0"),
    ({"alpha": 0}, r"alpha must be in \(0, 1\], got 0"),
    ({"alpha": [0.1, 1.5]}, r"alpha must be in \(0, 1\], got 1.5"),
    ({"alpha": []}, "alpha must be a number or a non-empty list"),
    ({"gamma": 1.1}, "gamma must be between 0 and 1, got 1.1"),
    ({"epsilon": [-0.1]}, "epsilon must be between 0 and 1, got -0.1"),
    ({"epsilon": "some"}, "epsilon must be a number"),
    ({"initial": float("nan")}, "initial must be a number"),
    ({"initial": float("inf")}, "initial must be a finite number"),
    ({"algorithm": "q_lambda", "lam": 2}, "lam must be between 0 and 1, got 2"),
    ({"traces": "dutch"}, "traces must be one of 'replacing', 'accumulating'"),
    ({"decay": "sometimes"}, "decay must be one of 'constant', 'exponential', 'linear'"),
    ({"decay_rate": 1}, r"decay_rate must be in \[0, 1\)"),
    ({"decay_steps": 0}, "decay_steps must be at least 1"),
    ({"min_epsilon": 3}, "min_epsilon must be between 0 and 1"),
    ({"episode_steps": 0}, "episode_steps must be at least 1"),
    ({"Q0": np.zeros((25, 3))}, r"Q0 must have shape \(25, 4\)"),
    ({"Q0": np.full((25, 4), np.nan)}, "Q0 must hold finite numbers"),
])
def test_bad_parameters_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        batch_run(cl.recorded_robot(), **{"steps": 5, **kwargs})


def test_the_environment_must_sample_batches():
    with pytest.raises(ValueError, match="env must have sample_batch"):
        batch_run("robot")


def test_q0_may_be_a_qtable_or_value_iteration_s_q_with_minus_infinity():
    world = cl.recorded_robot()
    _, planned = cl.value_iteration(world, 0.9)
    table = cl.QTable(world)
    table.values[...] = np.where(world.valid, planned, 0.0)
    a = batch_run(world, seeds=2, steps=5, Q0=planned)
    b = batch_run(world, seeds=2, steps=5, Q0=table)
    assert np.array_equal(a.Q, b.Q) and np.all(np.isfinite(a.Q))
