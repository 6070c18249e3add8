"""Linear action values over features, and the semi-gradient learners (lesson 07).

The learning claims are statistical over seeds. The default versions stop each
run as soon as the claim is met, which keeps them fast; the ``slow`` versions run
the full Sutton & Barto protocol (10 seeds × 100 episodes).
"""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.continuous import (
    LinearQ,
    LinearQLearning,
    LinearSarsaLambda,
    MountainCar,
    PoleBalance,
    RBFFeatures,
    TileCoder,
)
from crawlerlib.learning.agent import Transition

LOW, HIGH = np.array([-1.2, -0.07]), np.array([0.5, 0.07])


def tiles_q(initial=0.0, tilings=8):
    return LinearQ(TileCoder(LOW, HIGH, tilings=tilings, tiles=8), n_actions=3, initial=initial)


# --- the value function ----------------------------------------------------------------------

def test_values_are_the_weights_of_the_active_features():
    Q = tiles_q()
    Q.weights[...] = np.random.default_rng(0).normal(size=Q.weights.shape)
    state = np.array([-0.3, 0.01])
    phi = Q.features.transform(state)
    assert Q.action_values(state) == pytest.approx(Q.weights @ phi)
    assert Q.value(state, 2) == pytest.approx(Q.weights[2] @ phi)
    assert Q.max_value(state) == pytest.approx(max(Q.weights @ phi))
    states = np.random.default_rng(1).uniform(LOW, HIGH, size=(30, 2))
    assert Q.values_many(states) == pytest.approx(np.array([Q.action_values(s) for s in states]))


def test_initial_values_hold_in_every_state():
    for features in (TileCoder(LOW, HIGH, tilings=8), RBFFeatures.grid(LOW, HIGH, points=5)):
        Q = LinearQ(features, n_actions=3, initial=-5.0)
        assert Q.action_values([0.1, -0.03]) == pytest.approx([-5.0] * 3)
    Q.weights[0] = 9.0
    Q.reset()
    assert Q.action_values([0.1, -0.03]) == pytest.approx([-5.0] * 3)
    copy = Q.copy()
    copy.weights[1] = 1.0
    assert Q.value([0, 0], 1) == pytest.approx(-5.0)


def test_the_grid_policies_work_unchanged():
    Q = tiles_q()
    Q.weights[2] = 1.0  # push right is best everywhere
    state = np.array([-0.5, 0.0])
    assert cl.Greedy(Q, seed=0).select(state) == 2
    assert cl.EpsilonGreedy(Q, epsilon=0.3, seed=0).probabilities(state) == pytest.approx(
        [0.1, 0.1, 0.8])
    p = cl.Softmax(Q, temperature=1.0).probabilities(state)
    assert p == pytest.approx(np.exp([0, 0, 8]) / np.exp([0, 0, 8]).sum())


def test_the_cost_to_go_grid_for_plots():
    Q = tiles_q()
    Q.weights[1] = -1.0 / 8  # Q(s, no push) = -1, the others 0
    xs, vs, cost = Q.cost_to_go(LOW, HIGH, points=(30, 20))
    assert xs[[0, -1]] == pytest.approx(LOW[[0, 0]] + [0, 1.7]) and len(vs) == 20
    assert cost.shape == (20, 30) and np.all(cost == 0)
    xs, vs, values = Q.value_grid(LOW, HIGH, points=11)
    assert values.shape == (11, 11, 3) and values[..., 1] == pytest.approx(-np.ones((11, 11)))
    # The value grid of a 4-variable problem: vary two, hold the others.
    pole = LinearQ(TileCoder([-2.4, -2, -0.2, -3], [2.4, 2, 0.2, 3]), n_actions=2)
    xs, ys, values = pole.value_grid([-0.2, -3], [0.2, 3], points=5, dims=(2, 3),
                                     fixed=[0.5, 0, 0, 0])
    assert xs == pytest.approx(np.linspace(-0.2, 0.2, 5)) and values.shape == (5, 5, 2)


def test_wrong_arguments_are_explained():
    with pytest.raises(ValueError, match="features must be a feature map"):
        LinearQ([1, 2, 3], n_actions=3)
    with pytest.raises(ValueError, match="n_actions must be at least 1, got 0"):
        LinearQ(TileCoder(LOW, HIGH), n_actions=0)
    with pytest.raises(ValueError, match="initial must be 0 for RBFFeatures"):
        LinearQ(RBFFeatures([[0, 0]], 1.0, normalized=False), n_actions=2, initial=1.0)
    with pytest.raises(ValueError, match="Q must be a LinearQ"):
        LinearSarsaLambda(object())
    Q = tiles_q()
    with pytest.raises(ValueError, match="alpha must be in \\(0, 1\\], got 0"):
        LinearSarsaLambda(Q, alpha=0)
    with pytest.raises(ValueError, match="lam must be between 0 and 1, got 1.5"):
        LinearQLearning(Q, lam=1.5)
    with pytest.raises(ValueError, match="traces must be one of 'replacing', 'accumulating'"):
        LinearSarsaLambda(Q, traces="dutch")
    with pytest.raises(ValueError, match="dims must be two different state variables"):
        Q.value_grid(LOW, HIGH, dims=(0, 0))


# --- one update by hand ----------------------------------------------------------------------

def test_one_sarsa_step_by_hand():
    # 8 tiles of value 1: Q(s, a) = sum of 8 weights. All weights 0, r = -1, so
    # δ = -1 + 1.0 · 0 - 0 = -1 and each active weight moves by α δ = -0.1.
    Q = tiles_q()
    learner = LinearSarsaLambda(Q, alpha=0.1, gamma=1.0, lam=0.0)
    s, s2 = np.array([-0.5, 0.0]), np.array([-0.49, 0.001])
    delta = learner.observe(Transition(s, 2, -1.0, s2, next_action=0))
    assert delta == -1.0
    active = Q.features.active(s)[0]
    assert Q.weights[2, active] == pytest.approx([-0.1] * 8)
    assert np.count_nonzero(Q.weights) == 8 and Q.value(s, 2) == pytest.approx(-0.8)
    # At the goal there is nothing to bootstrap from: δ = r - Q(s, a) = -1 + 0.8.
    assert learner.observe(Transition(s, 2, -1.0, s2, terminated=True)) == pytest.approx(-0.2)


def test_traces_spread_the_error_over_the_recent_states():
    s1, s2, s3 = np.array([-0.9, 0.0]), np.array([-0.3, 0.03]), np.array([0.2, -0.05])
    for traces, expected in (("replacing", 1.0), ("accumulating", 1.0)):
        Q = tiles_q()
        learner = LinearSarsaLambda(Q, alpha=0.1, gamma=0.9, lam=0.5, traces=traces)
        learner.begin_episode()
        learner.observe(Transition(s1, 0, 0.0, s2, next_action=1))  # δ = 0: nothing moves
        learner.observe(Transition(s2, 1, 1.0, s3, next_action=2))  # δ = 1
        # s2's tiles get α δ · 1; s1's tiles (no tile shared) α δ · γλ = 0.045 each.
        assert Q.value(s2, 1) == pytest.approx(8 * 0.1 * expected)
        assert Q.value(s1, 0) == pytest.approx(8 * 0.1 * 0.45)
    # Visiting the same state twice: an accumulating trace grows to 1 + γλ, a replacing one stays 1.
    for traces, trace in (("replacing", 1.0), ("accumulating", 1.45)):
        learner = LinearSarsaLambda(tiles_q(), alpha=0.1, gamma=0.9, lam=0.5, traces=traces)
        learner.observe(Transition(s1, 0, 0.0, s1, next_action=0))
        learner.observe(Transition(s1, 0, 0.0, s1, next_action=0))
        active = learner.Q.features.active(s1)[0]
        assert learner.eligibility[0, active] == pytest.approx([trace * 0.45] * 8)
    learner.begin_episode()
    assert not learner.eligibility.any()


def test_q_learning_bootstraps_from_the_best_action_and_cuts_traces_after_exploring():
    Q = tiles_q()
    s, s2 = np.array([-0.5, 0.0]), np.array([0.1, 0.02])
    Q.weights[1, Q.features.active(s2)[0]] = 0.5  # Q(s2, 1) = 4, the best
    learner = LinearQLearning(Q, alpha=0.1, gamma=0.5, lam=0.8)
    assert learner.needs_next_action and not LinearQLearning(Q).needs_next_action
    delta = learner.observe(Transition(s, 0, -1.0, s2, next_action=2))  # 2 is exploratory
    assert delta == pytest.approx(-1.0 + 0.5 * 4.0)
    assert not learner.eligibility.any()
    learner.observe(Transition(s, 0, -1.0, s2, next_action=1))  # greedy: the trace stays
    assert learner.eligibility.any()


# --- learning --------------------------------------------------------------------------------

def mountain_car_run(seed, episodes=100, stop_after=None, lam=0.9):
    """Sutton & Barto's setting: 8 tilings of 8 × 8, α = 0.5/8, ε = 0, Q = 0 (optimistic)."""
    env = MountainCar()
    Q = tiles_q()
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed))
    agent.add_observer(LinearSarsaLambda(Q, alpha=0.5 / 8, gamma=1.0, lam=lam))
    experiment = cl.Experiment(agent, env, episodes=episodes, steps=5000, seed=seed)
    lengths = []

    def count(exp, episode, total):
        lengths.append(-total)
        if stop_after and len(lengths) >= stop_after and max(lengths[-stop_after:]) < 200:
            exp.stop()

    experiment.add_episode_observer(count)
    experiment.run()
    return np.array(lengths)


def test_sarsa_lambda_drives_the_mountain_car_up_within_100_episodes():
    # Stop each run at its third episode in a row under 200 steps.
    runs = [mountain_car_run(seed, stop_after=3) for seed in range(10)]
    reached = [len(r) < 100 or max(r[-3:]) < 200 for r in runs]
    assert sum(reached) >= 8
    assert np.median([len(r) for r in runs]) <= 30


@pytest.mark.slow
def test_sarsa_lambda_mountain_car_full_protocol():
    runs = np.array([mountain_car_run(seed) for seed in range(10)])
    assert np.sum(np.median(runs[:, -10:], axis=1) < 200) >= 8
    first_below = [int(np.argmax(r < 200)) if (r < 200).any() else 100 for r in runs]
    assert np.median(first_below) < 30
    # One-step SARSA (λ = 0, Fig. 10.2) gets there too within 100 episodes.
    one_step = np.array([mountain_car_run(seed, lam=0.0) for seed in range(10)])
    assert np.sum(np.median(one_step[:, -10:], axis=1) < 200) >= 8


def test_seeded_learning_runs_repeat_exactly():
    assert np.array_equal(mountain_car_run(5, episodes=3), mountain_car_run(5, episodes=3))


def test_q_learning_and_rbf_features_learn_the_mountain_car_too():
    env = MountainCar()
    for make in (lambda: LinearQLearning(tiles_q(), alpha=0.5 / 8),
                 lambda: LinearSarsaLambda(LinearQ(RBFFeatures.grid(LOW, HIGH, points=9), 3),
                                           alpha=0.5)):
        learner = make()
        agent = cl.Agent(cl.EpsilonGreedy(learner.Q, epsilon=0.0, seed=1))
        agent.add_observer(learner)
        experiment = cl.Experiment(agent, env, episodes=30, steps=5000, seed=1)
        experiment.run()
        assert np.mean(experiment.episode_rewards[-5:]) > -400 > experiment.episode_rewards[0]


POLE_LOW, POLE_HIGH = [-2.4, -2.0, -0.21, -3.0], [2.4, 2.0, 0.21, 3.0]


def pole_run(seed, episodes=100, stop_after=None):
    """Tile-coded SARSA(λ) on the 1983 cart-pole: 8 tilings of 4 × 4 × 8 × 8 tiles."""
    env = PoleBalance(max_steps=500)
    Q = LinearQ(TileCoder(POLE_LOW, POLE_HIGH, tilings=8, tiles=[4, 4, 8, 8]), n_actions=2)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed))
    agent.add_observer(LinearSarsaLambda(Q, alpha=0.5 / 8, gamma=0.99, lam=0.9))
    experiment = cl.Experiment(agent, env, episodes=episodes, steps=500, seed=seed)
    lengths = []

    def count(exp, episode, total):
        lengths.append(len(exp.history) - sum(lengths))
        if stop_after and len(lengths) >= stop_after and min(lengths[-stop_after:]) == 500:
            exp.stop()

    experiment.add_episode_observer(count)
    experiment.run()
    return np.array(lengths), agent, Q


def test_sarsa_lambda_learns_to_balance_the_pole():
    # Trained until it holds the pole for the full 500 steps (10 s) three episodes in a row.
    runs = [pole_run(seed, stop_after=3)[0] for seed in range(6)]
    assert sum(len(r) < 100 or min(r[-3:]) == 500 for r in runs) >= 5


@pytest.mark.slow
def test_the_trained_greedy_policy_balances_the_pole_from_new_starts():
    held = []
    for seed in range(10):
        _, agent, Q = pole_run(seed, episodes=100)
        agent.policy, agent.observers = cl.Greedy(Q, seed=seed), []  # frozen: no more learning
        test = cl.Experiment(agent, PoleBalance(max_steps=500), episodes=5, steps=500,
                             seed=1000 + seed)
        test.run()
        held.append(sum(t for t in test.history.truncated))
    assert sum(h >= 4 for h in held) >= 8  # held for 500 steps from at least 4 of 5 starts


def test_the_trace_kinds_are_the_grid_learners_ones():
    from crawlerlib.continuous import linear
    from crawlerlib.learning import learners

    assert linear.TRACES is learners.TRACES


# --- what a learner refuses (issue 13 item 8, as the tabular learners) -----------------------

LEARNERS = [lambda Q: LinearSarsaLambda(Q, lam=0.9), lambda Q: LinearSarsaLambda(Q, lam=0.0),
            lambda Q: LinearQLearning(Q, lam=0.0), lambda Q: LinearQLearning(Q, lam=0.9)]


@pytest.mark.parametrize("make", LEARNERS)
@pytest.mark.parametrize("reward", [np.nan, np.inf, -np.inf, np.float32("nan"), "1", None])
def test_a_reward_that_is_not_a_finite_number_is_refused_and_nothing_is_learned(make, reward):
    Q = tiles_q(initial=-1.0)
    learner = make(Q)
    s = np.array([-0.5, 0.0])
    before = Q.weights.copy()
    with pytest.raises(ValueError, match=r"reward .* for action 2 in state \[-0\.5, 0\.0\]: a reward "
                                         r"must be a finite number; Linear\w+ learned nothing"):
        learner.observe(Transition(s, 2, reward, s, next_action=0))
    assert np.array_equal(Q.weights, before) and not learner.eligibility.any()


@pytest.mark.parametrize("make", LEARNERS)
@pytest.mark.parametrize("field", ["action", "next_action"])
@pytest.mark.parametrize("value", [-1, 3, 1.0, True, np.bool_(True), "1"])
def test_an_action_that_is_not_one_of_the_tables_is_refused(make, field, value):
    """-1 used to write into the last action's weights without a word."""
    Q = tiles_q()
    learner = make(Q)
    s = np.array([-0.5, 0.0])
    step = {"action": 1, "next_action": 0, field: value}
    with pytest.raises(ValueError, match=rf"{field} must be an action of the LinearQ: a whole "
                                         rf"number from 0 to 2 .*, got {value!r}"):
        learner.observe(Transition(s, step["action"], -1.0, s, next_action=step["next_action"]))
    assert not Q.weights.any() and not learner.eligibility.any()


@pytest.mark.parametrize("make", LEARNERS)
@pytest.mark.parametrize("field, state", [("state", [np.nan, 0.0]), ("next_state", [0.0, np.inf]),
                                          ("state", [0.1, 0.0, 0.0])])
def test_a_state_that_is_not_finite_numbers_of_the_right_length_is_refused(make, field, state):
    Q = tiles_q()
    learner = make(Q)
    s = np.array([-0.5, 0.0])
    step = {"state": s, "next_state": s, field: np.array(state)}
    with pytest.raises(ValueError, match="a state must (be finite numbers|have 2 numbers)"):
        learner.observe(Transition(step["state"], 1, -1.0, step["next_state"], next_action=0))
    assert not Q.weights.any()


def test_numpy_numbers_are_fine():
    Q = tiles_q()
    learner = LinearSarsaLambda(Q, lam=0.0)
    s = np.array([-0.5, 0.0])
    assert learner.observe(Transition(s, np.int64(1), np.float32(-1.0), s,
                                      next_action=np.int32(2))) == -1.0
