"""TD learners: the update rules, traces, λ = 0, convergence to value iteration, bad parameters."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.agent import Transition

UP, DOWN, LEFT, RIGHT = cl.Action


@pytest.fixture
def world():
    return cl.GridWorld(2, 3, max_steps=None)


def t(s, a, r, s2, next_action=None, terminated=False, next_mask=None):
    return Transition(s, a, r, s2, terminated, False, next_action, next_mask)


def random_world(seed, rows=2, cols=3, slip=0.0):
    rng = np.random.default_rng(seed)
    return cl.GridWorld(rows, cols, rng.integers(-5, 6, (rows, cols, 4)).astype(float),
                        slip=slip, max_steps=None)


# --- one update ---------------------------------------------------------------------------


def test_q_learning_update(world):
    Q = cl.QTable(world)
    Q[1] = [100.0, 2.0, 3.0, 1.0]  # B0: UP impossible, best possible is LEFT = 3
    learner = cl.QLearning(Q, alpha=0.5, gamma=0.9)
    delta = learner.observe(t(0, RIGHT, 1.0, 1))
    assert delta == pytest.approx(1 + 0.9 * 3)
    assert Q[0, RIGHT] == pytest.approx(0.5 * delta)


def test_terminal_transitions_do_not_bootstrap(world):
    for learner_class in (cl.QLearning, cl.Sarsa):
        Q = cl.QTable(world, initial=10.0)
        learner = learner_class(Q, alpha=1.0, gamma=0.9)
        learner.observe(t(0, RIGHT, 2.0, 1, next_action=LEFT, terminated=True))
        assert Q[0, RIGHT] == 2.0
    Q = cl.QTable(world, initial=10.0)
    cl.ExpectedSarsa(Q, cl.EpsilonGreedy(Q, 0.1), alpha=1.0).observe(t(0, RIGHT, 2.0, 1, terminated=True))
    assert Q[0, RIGHT] == 2.0


def test_sarsa_uses_the_next_action(world):
    Q = cl.QTable(world)
    Q[1] = [0.0, 2.0, 3.0, 1.0]
    learner = cl.Sarsa(Q, alpha=1.0, gamma=0.5)
    assert learner.observe(t(0, RIGHT, 1.0, 1, next_action=RIGHT)) == pytest.approx(1 + 0.5 * 1)
    assert cl.Sarsa.needs_next_action and not cl.QLearning.needs_next_action


def test_expected_sarsa_averages_over_the_policy_and_ignores_impossible_moves(world):
    Q = cl.QTable(world)
    Q[1] = [1000.0, 2.0, 4.0, 1.0]  # UP impossible in B0
    policy = cl.EpsilonGreedy(Q, 0.3)
    learner = cl.ExpectedSarsa(Q, policy, alpha=1.0, gamma=1.0)
    expected = 0.1 * 2 + (0.1 + 0.7) * 4 + 0.1 * 1
    assert learner.observe(t(0, RIGHT, 0.0, 1, next_mask=[0, 1, 1, 1])) == pytest.approx(expected)
    assert learner.observe(t(0, RIGHT, 0.0, 1)) == pytest.approx(expected - Q[0, RIGHT])  # mask from Q


def test_expected_sarsa_with_a_greedy_policy_is_q_learning():
    world = random_world(3)
    history = cl.Experiment(cl.Agent(cl.RandomPolicy(seed=3)), world, steps=500, seed=3).run()
    Q1, Q2 = cl.QTable(world), cl.QTable(world)
    history.replay_into(cl.QLearning(Q1, 0.3, 0.8), cl.ExpectedSarsa(Q2, cl.Greedy(Q2), 0.3, 0.8))
    assert np.allclose(Q1.values, Q2.values)


def test_alpha_and_gamma_may_change_between_steps(world):
    Q = cl.QTable(world)
    learner = cl.QLearning(Q, alpha=0.5)
    learner.observe(t(0, RIGHT, 1.0, 1))
    learner.alpha = 1.0
    learner.observe(t(0, RIGHT, 4.0, 1))
    assert Q[0, RIGHT] == 4.0
    assert repr(learner) == "QLearning(alpha=1, gamma=0.9)"


# --- traces -------------------------------------------------------------------------------


def test_sarsa_lambda_spreads_the_td_error_back_along_the_trace():
    world = cl.GridWorld(1, 4, max_steps=None)
    Q = cl.QTable(world)
    learner = cl.SarsaLambda(Q, alpha=1.0, gamma=0.5, lam=0.5)
    learner.observe(t(0, RIGHT, 0.0, 1, next_action=RIGHT))
    learner.observe(t(1, RIGHT, 0.0, 2, next_action=RIGHT))
    learner.observe(t(2, RIGHT, 8.0, 3, next_action=LEFT))
    # δ = 8 reaches A0 with (γλ)² = 1/16 and B0 with γλ = 1/4
    assert Q[2, RIGHT] == 8.0 and Q[1, RIGHT] == 2.0 and Q[0, RIGHT] == 0.5


def test_accumulating_traces_add_up_and_replacing_do_not():
    world = cl.GridWorld(1, 2, max_steps=None)
    results = {}
    for traces in ("replacing", "accumulating"):
        Q = cl.QTable(world)
        learner = cl.SarsaLambda(Q, alpha=1.0, gamma=1.0, lam=1.0, traces=traces)
        learner.observe(t(0, RIGHT, 0.0, 1, next_action=LEFT))
        learner.observe(t(1, LEFT, 0.0, 0, next_action=RIGHT))
        learner.observe(t(0, RIGHT, 1.0, 1, next_action=LEFT))
        results[traces] = Q[0, RIGHT]
    assert results == {"replacing": 1.0, "accumulating": 2.0}


def test_watkins_q_lambda_cuts_traces_after_an_exploratory_action():
    world = cl.GridWorld(1, 4, max_steps=None)
    Q = cl.QTable(world)
    Q[2] = [0.0, 0.0, 0.0, 1.0]  # in C0 the greedy action is RIGHT
    learner = cl.QLambda(Q, alpha=1.0, gamma=1.0, lam=1.0)
    learner.observe(t(1, RIGHT, 0.0, 2, next_action=LEFT))  # LEFT is exploratory
    assert not learner.eligibility.any()
    learner.observe(t(2, LEFT, 0.0, 1, next_action=RIGHT))
    assert learner.eligibility[2, LEFT] == 1.0


def test_begin_episode_clears_the_traces(world):
    learner = cl.SarsaLambda(cl.QTable(world), lam=0.9)
    learner.observe(t(0, RIGHT, 1.0, 1, next_action=RIGHT))
    assert learner.eligibility.any()
    learner.begin_episode()
    assert not learner.eligibility.any()


@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_sarsa_lambda_with_lambda_zero_is_sarsa(traces):
    tables = []
    for learner_class, extra in ((cl.Sarsa, {}), (cl.SarsaLambda, {"lam": 0.0, "traces": traces})):
        world = random_world(5, slip=0.2)
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, 0.2, seed=5))
        agent.add_observer(learner_class(Q, alpha=0.4, gamma=0.9, **extra))
        cl.Experiment(agent, world, episodes=3, steps=300, seed=5).run()
        tables.append(Q.values)
    assert np.array_equal(tables[0], tables[1])


@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_q_lambda_with_lambda_zero_is_q_learning(traces):
    world = random_world(6, slip=0.2)
    Q = cl.QTable(world)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.2, seed=6))
    agent.add_observer(cl.QLambda(Q, alpha=0.4, gamma=0.9, lam=0.0, traces=traces))
    history = cl.Experiment(agent, world, episodes=3, steps=300, seed=6).run()
    replayed = cl.QTable(world)
    history.replay_into(cl.QLearning(replayed, alpha=0.4, gamma=0.9))
    assert np.array_equal(Q.values, replayed.values)


# --- convergence --------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_q_learning_converges_to_value_iteration_on_a_deterministic_world(seed):
    world = random_world(seed)
    Q = cl.QTable(world)
    agent = cl.Agent(cl.RandomPolicy(seed=seed))  # off-policy: learns from random moves
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.8))
    cl.Experiment(agent, world, steps=6000, seed=seed).run()
    _, planned = cl.value_iteration(world, gamma=0.8, theta=1e-12)
    assert np.allclose(Q.values[world.valid], planned[world.valid], atol=1e-6)


# --- bad parameters -----------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    ({"alpha": 0}, r"alpha must be in \(0, 1\], got 0"),
    ({"alpha": 1.5}, r"alpha must be in \(0, 1\], got 1.5"),
    ({"alpha": "big"}, "alpha must be a number"),
    ({"gamma": -0.1}, "gamma must be between 0 and 1, got -0.1"),
    ({"gamma": float("nan")}, "gamma must be a number"),
])
@pytest.mark.parametrize("learner_class", [cl.QLearning, cl.Sarsa, cl.QLambda, cl.SarsaLambda])
def test_bad_alpha_and_gamma(world, learner_class, kwargs, message):
    with pytest.raises(ValueError, match=message):
        learner_class(cl.QTable(world), **kwargs)


@pytest.mark.parametrize("kwargs, message", [
    ({"lam": 1.2}, "lam must be between 0 and 1, got 1.2"),
    ({"lam": None}, "lam must be a number"),
    ({"traces": "dutch"}, "traces must be one of 'replacing', 'accumulating'"),
])
def test_bad_trace_parameters(world, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.SarsaLambda(cl.QTable(world), **kwargs)


def test_assigning_a_bad_value_keeps_the_old_one(world):
    learner = cl.QLambda(cl.QTable(world), alpha=0.2, lam=0.5)
    for name in ("alpha", "gamma", "lam"):
        with pytest.raises(ValueError, match=name):
            setattr(learner, name, 7)
    assert (learner.alpha, learner.gamma, learner.lam) == (0.2, 0.9, 0.5)


# --- what a learner refuses ------------------------------------------------------------------


def every_learner(Q):
    return [cl.QLearning(Q), cl.Sarsa(Q), cl.ExpectedSarsa(Q, cl.EpsilonGreedy(Q, 0.1)),
            cl.QLambda(Q), cl.SarsaLambda(Q)]


@pytest.mark.parametrize("reward", [float("nan"), float("inf"), -float("inf"), np.float64("nan")])
@pytest.mark.parametrize("index", range(5))
def test_a_reward_that_is_not_finite_is_refused_naming_the_state_and_the_action(world, reward, index):
    Q = cl.QTable(world)
    learner = every_learner(Q)[index]
    with pytest.raises(ValueError, match=r"reward .*(nan|inf) for RIGHT in state 1 \(B0\)"):
        learner.observe(t(1, RIGHT, reward, 2, next_action=LEFT))
    assert np.all(Q.values == 0.0)  # nothing was learned from it


def test_a_nan_in_a_worlds_rewards_stops_the_run_at_that_move():
    world = cl.GridWorld(1, 3, max_steps=None)
    world.rewards[0, 1, RIGHT] = np.nan  # a public array: anything can be written into it
    Q = cl.QTable(world)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 1.0, seed=0))
    agent.add_observer(cl.QLearning(Q, alpha=0.5))
    experiment = cl.Experiment(agent, world, steps=200, seed=0)
    with pytest.raises(ValueError, match=r"reward nan for RIGHT in state 1 \(B0\)"):
        experiment.run()
    assert np.all(np.isfinite(Q.values))  # the table stays good to save
    assert experiment.history.state[-1] != 1 or experiment.history.action[-1] != RIGHT


@pytest.mark.parametrize("field, value", [("state", -1), ("next_state", -1), ("state", 6),
                                          ("next_state", 6), ("action", 4), ("action", -1),
                                          ("state", None), ("state", 1.5)])
@pytest.mark.parametrize("index", range(5))
def test_a_state_or_action_outside_the_table_is_refused(world, field, value, index):
    Q = cl.QTable(world)  # 2 × 3: states 0 to 5
    learner = every_learner(Q)[index]
    transition = t(1, RIGHT, 1.0, 2, next_action=LEFT)
    setattr(transition, field, value)
    with pytest.raises(ValueError, match=f"{field} must be"):
        learner.observe(transition)
    assert np.all(Q.values == 0.0)  # state -1 no longer writes into the last state


def test_expected_sarsa_refuses_a_policy_over_a_table_of_another_world(world):
    other = cl.QTable(cl.GridWorld(3, 3))
    with pytest.raises(ValueError, match=r"3 × 3 .* 2 × 3"):
        cl.ExpectedSarsa(cl.QTable(world), cl.EpsilonGreedy(other, 0.1))


# --- the registry -------------------------------------------------------------------------


def test_the_registry_names_every_learner_class_once():
    from crawlerlib.learning import learners

    classes = {kind for kind in vars(learners).values() if isinstance(kind, type)
               and issubclass(kind, learners.TDLearner) and not kind.__name__.startswith("_")
               and kind is not learners.TDLearner}
    assert {info.kind for info in learners.LEARNERS.values()} == classes
    labels = [info.label for info in learners.LEARNERS.values()]
    assert len(set(labels)) == len(labels) == len(learners.LEARNERS)
    assert all(name == info.name for name, info in learners.LEARNERS.items())


@pytest.mark.parametrize("name", list(cl.learning.learners.LEARNERS))
def test_each_registry_entry_makes_its_learner_with_the_given_parameters(world, name):
    from crawlerlib.learning.learners import LEARNERS, learner_info, make_learner

    info = LEARNERS[name]
    Q = cl.QTable(world)
    learner = make_learner(name, Q, alpha=0.3, gamma=0.7, lam=0.4, traces="accumulating",
                           policy=cl.EpsilonGreedy(Q, 0.2))
    assert type(learner) is info.kind and learner.Q is Q
    assert (learner.alpha, learner.gamma) == (0.3, 0.7)
    assert learner.needs_next_action == info.needs_next_action
    if info.needs_lambda:
        assert (learner.lam, learner.traces) == (0.4, "accumulating")
    assert not hasattr(learner, "lam") or info.needs_lambda
    assert learner_info(info.label) is info


def test_the_registry_says_which_learners_are_on_policy_and_need_lambda():
    from crawlerlib.learning.learners import LEARNERS

    assert {n for n, i in LEARNERS.items() if i.on_policy} == {"sarsa", "expected_sarsa", "sarsa_lambda"}
    assert {n for n, i in LEARNERS.items() if i.needs_lambda} == {"q_lambda", "sarsa_lambda"}
    assert {n for n, i in LEARNERS.items() if i.needs_next_action} == {"sarsa", "q_lambda", "sarsa_lambda"}
    assert LEARNERS["q_lambda"].parameters == ("alpha", "gamma", "lam")


def test_batch_runs_learners_are_the_registrys():
    """batch_run's learners are registry entries with the same class, traces and ranges."""
    from crawlerlib.learning import batch
    from crawlerlib.learning.learners import LEARNERS, RANGES

    assert batch.ALGORITHMS == {n: LEARNERS[n].kind.__name__ for n in batch.ALGORITHMS}
    assert set(batch.ON_POLICY) == {n for n in batch.ALGORITHMS if LEARNERS[n].needs_next_action}
    assert set(batch.WITH_TRACES) == {n for n in batch.ALGORITHMS if LEARNERS[n].needs_lambda}
    for name in ("alpha", "gamma", "lam"):
        assert batch.RANGES[name] == RANGES[name][:3]


def test_an_unknown_learner_is_named_with_the_ones_there_are(world):
    from crawlerlib.learning.learners import make_learner

    with pytest.raises(ValueError, match=r"algorithm must be one of 'q_learning', .*'sarsa_lambda'.*"
                                         r"got 'td0'"):
        make_learner("td0", cl.QTable(world))


def test_the_learners_check_alpha_against_the_registrys_range(world):
    from crawlerlib.learning.learners import RANGES

    assert RANGES["alpha"].low_open and RANGES["alpha"][:2] == (0.0, 1.0)
    learner = cl.QLearning(cl.QTable(world))
    for alpha in (0.0, 1.5):
        with pytest.raises(ValueError, match=f"alpha must be .*, got {alpha}"):
            learner.alpha = alpha
        with pytest.raises(ValueError, match=f"alpha must be .*, got {alpha}"):
            RANGES["alpha"].check("alpha", alpha)
    low, high = RANGES["alpha"].shown
    learner.alpha, learner.alpha = low, high  # a slider's ends are allowed
