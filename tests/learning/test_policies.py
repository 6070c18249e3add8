"""Policies: ε-greedy, decays, Softmax, greedy, random and the human trainer."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.policies import best_actions, best_indices

UP, DOWN, LEFT, RIGHT = cl.Action


@pytest.fixture
def Q():
    return cl.QTable(cl.GridWorld(3, 3))


def frequencies(policy, state, mask, n=8_000):
    return np.bincount([policy.select(state, mask) for _ in range(n)], minlength=4) / n


def close(freq, p, n=8_000):
    """Within 5 standard errors of the binomial proportion."""
    return np.all(np.abs(freq - p) <= 5 * np.sqrt(p * (1 - p) / n) + 1e-12)


# --- ε-greedy -------------------------------------------------------------------------------


def test_epsilon_greedy_frequencies_match_its_probabilities(Q):
    Q[4] = [1.0, 5.0, 2.0, 0.0]
    policy = cl.EpsilonGreedy(Q, epsilon=0.3, seed=1)
    p = policy.probabilities(4, [1, 1, 1, 1])
    assert np.allclose(p, [0.075, 0.775, 0.075, 0.075])
    assert close(frequencies(policy, 4, [1, 1, 1, 1]), p)


def test_epsilon_greedy_explores_only_possible_actions(Q):
    Q[0] = [99.0, 1.0, 99.0, 0.0]  # UP and LEFT impossible in A0
    policy = cl.EpsilonGreedy(Q, epsilon=0.5, seed=2)
    mask = [0, 1, 0, 1]
    p = policy.probabilities(0, mask)
    assert np.allclose(p, [0, 0.75, 0, 0.25])
    assert close(frequencies(policy, 0, mask), p)


def test_ties_among_best_actions_are_broken_at_random(Q):
    Q[4] = [3.0, 1.0, 3.0, 3.0]
    greedy = cl.EpsilonGreedy(Q, epsilon=0.0, seed=3)
    assert close(frequencies(greedy, 4, None), np.array([1, 0, 1, 1]) / 3)
    assert list(best_indices(Q[4], [1, 1, 0, 1])) == [0, 3]
    assert best_actions is best_indices  # the older name still works
    assert close(frequencies(cl.Greedy(Q, seed=3), 4, [1, 1, 0, 1]), np.array([0.5, 0, 0, 0.5]))


def test_epsilon_zero_and_one(Q):
    Q[4] = [0.0, 0.0, 7.0, 0.0]
    assert {cl.EpsilonGreedy(Q, 0.0, seed=0).select(4) for _ in range(200)} == {LEFT}
    assert close(frequencies(cl.EpsilonGreedy(Q, 1.0, seed=0), 4, None), np.full(4, 0.25))


def test_seeded_policies_repeat_their_choices(Q):
    first = [cl.EpsilonGreedy(Q, 0.5, seed=7).select(4) for _ in range(1)]
    policy_a, policy_b = cl.EpsilonGreedy(Q, 0.5, seed=7), cl.EpsilonGreedy(Q, 0.5, seed=7)
    assert [policy_a.select(4) for _ in range(50)] == [policy_b.select(4) for _ in range(50)]
    policy_a.seed(7)
    assert [policy_a.select(4)] == first


def test_an_all_zero_mask_is_a_clear_error(Q):
    with pytest.raises(ValueError, match="no action is possible"):
        cl.EpsilonGreedy(Q, 0.1).select(4, [0, 0, 0, 0])


def test_parameters_may_change_between_two_steps(Q):
    Q[4] = [0.0, 0.0, 7.0, 0.0]
    policy = cl.EpsilonGreedy(Q, 1.0, seed=0)
    assert len({policy.select(4) for _ in range(100)}) == 4
    policy.epsilon = 0.0
    assert {policy.select(4) for _ in range(100)} == {LEFT}
    Q[4, UP] = 9.0  # the policy reads the table live
    assert policy.select(4) == UP


# --- decays ---------------------------------------------------------------------------------


def epsilons(policy, steps):
    out = []
    for _ in range(steps):
        policy.after_step()
        out.append(policy.epsilon)
    return np.array(out)


def test_constant_epsilon_stays(Q):
    assert np.all(epsilons(cl.EpsilonGreedy(Q, 0.2), 50) == 0.2)


def test_exponential_decay_loses_a_fraction_per_step_down_to_the_minimum(Q):
    policy = cl.EpsilonGreedy(Q, 0.5, decay="exponential", decay_rate=0.1, min_epsilon=0.05)
    got = epsilons(policy, 40)
    assert np.allclose(got, np.maximum(0.05, 0.5 * 0.9 ** np.arange(1, 41)))
    assert got[-1] == 0.05


def test_linear_decay_reaches_the_minimum_after_decay_steps(Q):
    policy = cl.EpsilonGreedy(Q, 0.5, decay="linear", decay_steps=4, min_epsilon=0.1)
    assert np.allclose(epsilons(policy, 6), [0.4, 0.3, 0.2, 0.1, 0.1, 0.1])


def test_decay_never_raises_epsilon_to_the_minimum(Q):
    for decay in ("linear", "exponential"):
        policy = cl.EpsilonGreedy(Q, 0.6, decay=decay, decay_steps=10, min_epsilon=0.5)
        policy.epsilon = 0.1  # a slider may set ε below the floor of its decay
        assert np.all(epsilons(policy, 30) == 0.1)


def test_a_minimum_above_the_starting_epsilon_is_refused(Q):
    with pytest.raises(ValueError, match=r"min_epsilon \(0.5\) must not be above epsilon \(0.1\)"):
        cl.EpsilonGreedy(Q, epsilon=0.1, min_epsilon=0.5)
    policy = cl.EpsilonGreedy(Q, epsilon=0.3, decay="linear", min_epsilon=0.1)
    with pytest.raises(ValueError, match="min_epsilon"):
        policy.min_epsilon = 0.4
    assert policy.min_epsilon == 0.1


def test_restart_decay_starts_a_linear_decay_again_from_the_present_epsilon(Q):
    policy = cl.EpsilonGreedy(Q, 0.5, decay="linear", decay_steps=5, min_epsilon=0.0)
    epsilons(policy, 5)
    assert policy.epsilon == 0.0
    policy.epsilon = 0.25
    policy.restart_decay()
    assert np.allclose(epsilons(policy, 6), [0.2, 0.15, 0.1, 0.05, 0.0, 0.0])
    policy.restart_decay(epsilon=1.0)  # or from a new ε
    assert np.allclose(epsilons(policy, 2), [0.8, 0.6])
    with pytest.raises(ValueError, match="epsilon must be between 0 and 1, got 2"):
        policy.restart_decay(epsilon=2)
    assert policy.epsilon == pytest.approx(0.6)


def test_a_slider_may_raise_epsilon_during_a_decay(Q):
    policy = cl.EpsilonGreedy(Q, 0.5, decay="linear", decay_steps=5, min_epsilon=0.0)
    epsilons(policy, 5)
    policy.epsilon = 0.9
    assert epsilons(policy, 1)[0] == pytest.approx(0.8)


@pytest.mark.parametrize("kwargs, message", [
    ({"epsilon": 1.5}, "epsilon must be between 0 and 1, got 1.5"),
    ({"epsilon": -0.1}, "epsilon must be between 0 and 1"),
    ({"epsilon": "0.1"}, "epsilon must be a number"),
    ({"epsilon": None}, "epsilon must be a number"),
    ({"decay": "cosine"}, "decay must be one of 'constant', 'exponential', 'linear'"),
    ({"decay_rate": 1.0}, r"decay_rate must be in \[0, 1\), got 1.0"),
    ({"decay_steps": 0}, "decay_steps must be at least 1"),
    ({"decay_steps": 2.5}, "decay_steps must be a whole number"),
    ({"min_epsilon": 2}, "min_epsilon must be between 0 and 1"),
])
def test_bad_epsilon_greedy_parameters(Q, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.EpsilonGreedy(Q, **kwargs)


def test_assignments_are_validated_too(Q):
    policy = cl.EpsilonGreedy(Q, 0.1)
    with pytest.raises(ValueError, match="epsilon must be between 0 and 1, got 3"):
        policy.epsilon = 3
    assert policy.epsilon == 0.1


# --- Softmax, greedy, random ----------------------------------------------------------------


def test_softmax_probabilities_are_boltzmann_over_possible_actions(Q):
    Q[0] = [50.0, 1.0, 50.0, 2.0]  # UP and LEFT impossible
    policy = cl.Softmax(Q, temperature=2.0, seed=4)
    weights = np.exp(np.array([1.0, 2.0]) / 2.0)
    p = policy.probabilities(0, [0, 1, 0, 1])
    assert np.allclose(p, [0, weights[0] / weights.sum(), 0, weights[1] / weights.sum()])
    assert close(frequencies(policy, 0, [0, 1, 0, 1]), p)


def test_softmax_is_stable_for_large_values_and_extreme_temperatures(Q):
    Q[4] = [1000.0, 999.0, -1000.0, 0.0]
    assert np.allclose(cl.Softmax(Q, 1.0).probabilities(4).sum(), 1.0)
    assert np.allclose(cl.Softmax(Q, 1e-6).probabilities(4), [1, 0, 0, 0])
    assert np.allclose(cl.Softmax(Q, 1e9).probabilities(4), 0.25)


@pytest.mark.parametrize("bad", [0, -1, "hot", float("nan"), float("inf"), 1e-300, 1e300])
def test_softmax_temperature_must_be_positive_and_in_range(Q, bad):
    with pytest.raises(ValueError, match="temperature must be"):
        cl.Softmax(Q, temperature=bad)


def test_softmax_at_its_coldest_is_greedy_even_for_huge_values(Q):
    Q[4] = [1e303, 5e302, -1e303, 0.0]
    p = cl.Softmax(Q, 1e-6).probabilities(4)
    assert np.all(np.isfinite(p)) and np.allclose(p, [1, 0, 0, 0])


def test_greedy_probabilities_split_over_ties(Q):
    Q[4] = [2.0, 2.0, 1.0, 0.0]
    assert np.allclose(cl.Greedy(Q).probabilities(4), [0.5, 0.5, 0, 0])


def test_random_policy_is_uniform_over_possible_actions():
    policy = cl.RandomPolicy(seed=5)
    assert np.allclose(policy.probabilities(0, [0, 1, 1, 1]), [0, 1 / 3, 1 / 3, 1 / 3])
    assert close(frequencies(policy, 0, [0, 1, 1, 1]), np.array([0, 1, 1, 1]) / 3)


@pytest.mark.parametrize("bad, message", [
    (0, "n_actions must be at least 1, got 0"),
    (-2, "n_actions must be at least 1, got -2"),
    (2.5, "n_actions must be a whole number, got 2.5"),
])
def test_random_policy_needs_a_whole_number_of_actions(bad, message):
    with pytest.raises(ValueError, match=message):
        cl.RandomPolicy(n_actions=bad)


@pytest.mark.parametrize("make", [
    lambda Q: cl.EpsilonGreedy(Q, 0.0), lambda Q: cl.EpsilonGreedy(Q, 1.0), lambda Q: cl.Greedy(Q),
    lambda Q: cl.Softmax(Q, 1.0), lambda Q: cl.RandomPolicy(), lambda Q: cl.HumanTrainer(Q),
])
@pytest.mark.parametrize("mask", [[1, 1], [1, 1, 1, 1, 1], [[1, 1], [1, 1]]])
def test_a_mask_of_the_wrong_size_is_refused(Q, make, mask):
    policy = make(Q)
    if isinstance(policy, cl.HumanTrainer):
        policy.push(cl.Action.RIGHT)
    for ask in (policy.select, policy.probabilities):
        with pytest.raises(ValueError, match=r"mask must have one flag per action \(4\)"):
            ask(4, mask)


# --- the human trainer ----------------------------------------------------------------------


def test_human_trainer_plays_its_queue_in_order(Q):
    trainer = cl.HumanTrainer(Q)
    for action in (RIGHT, "down", 0, np.int64(2)):
        trainer.push(action)
    assert trainer.waiting == 4
    assert [trainer.select(4) for _ in range(4)] == [RIGHT, DOWN, UP, LEFT]
    assert trainer.waiting == 0


def test_human_trainer_greedy_uses_the_table_with_random_ties(Q):
    Q[4] = [1.0, 3.0, 3.0, 0.0]
    trainer = cl.HumanTrainer(Q, seed=6)
    chosen = set()
    for _ in range(60):
        trainer.push("greedy")
        chosen.add(trainer.select(4, [1, 1, 1, 1]))
    assert chosen == {DOWN, LEFT}


def test_human_trainer_waits_or_falls_back_when_the_queue_is_empty(Q):
    with pytest.raises(LookupError, match="push one first"):
        cl.HumanTrainer(Q).select(4)
    Q[4] = [0.0, 0.0, 0.0, 5.0]
    trainer = cl.HumanTrainer(Q, fallback=cl.Greedy(Q))
    assert trainer.select(4) == RIGHT
    assert np.allclose(trainer.probabilities(4), [0, 0, 0, 1])


def test_human_trainer_probabilities_show_the_next_queued_action(Q):
    trainer = cl.HumanTrainer(Q)
    trainer.push(UP)
    assert list(trainer.probabilities(4)) == [1, 0, 0, 0]
    trainer.clear()
    assert trainer.waiting == 0


@pytest.mark.parametrize("bad", ["jump", 4, -1, 1.5, None])
def test_human_trainer_rejects_unknown_actions(Q, bad):
    with pytest.raises(ValueError, match="action must be"):
        cl.HumanTrainer(Q).push(bad)


def test_greedy_needs_the_table(Q):
    trainer = cl.HumanTrainer()
    trainer.push("greedy")
    with pytest.raises(ValueError, match="HumanTrainer\\(Q\\)"):
        trainer.select(4)


def test_a_human_trainer_drives_an_agent_while_q_learning_watches():
    world = cl.GridWorld(1, 3, np.array([[[0, 0, 0, 1], [0, 0, 0, 2], [0, 0, 0, 0]]], float),
                         max_steps=None)
    Q = cl.QTable(world)
    trainer = cl.HumanTrainer(Q)
    agent = cl.Agent(trainer)
    agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=0.5))
    experiment = cl.Experiment(agent, world, steps=10)
    for action in (RIGHT, RIGHT, LEFT, LEFT):
        trainer.push(action)
    experiment.run(max_steps=4)
    assert experiment.history.action == [RIGHT, RIGHT, LEFT, LEFT]
    assert Q[0, RIGHT] == 1.0 and Q[1, RIGHT] == 2.0


def test_the_policies_check_their_parameters_against_policies_ranges():
    from crawlerlib.learning.policies import MAX_TEMPERATURE, MIN_TEMPERATURE, RANGES

    Q = cl.QTable(cl.GridWorld(2, 2))
    eps = cl.EpsilonGreedy(Q, 0.5)
    for name in ("epsilon", "decay_rate"):
        low, high = RANGES[name].shown
        setattr(eps, name, low)
        setattr(eps, name, high)  # a slider's ends are allowed
    with pytest.raises(ValueError, match=r"decay_rate must be .*, got 1"):
        eps.decay_rate = 1
    assert RANGES["temperature"][:2] == (MIN_TEMPERATURE, MAX_TEMPERATURE)
    low, high = RANGES["temperature"].shown
    assert cl.Softmax(Q, low).temperature == low and cl.Softmax(Q, high).temperature == high
