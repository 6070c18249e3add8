"""Value iteration against exact oracles: a linear solve of the Bellman equation and pymdptoolbox."""

import warnings

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.planning import bellman_backup, model_of, state_values, value_iteration_sweeps

mdp = pytest.importorskip("mdptoolbox.mdp")

IMPOSSIBLE = -1e6  # pymdptoolbox has no action masks: an impossible move stays put at a huge cost


def random_world(seed, rows=3, cols=4, slip=0.0, terminals=(), walls=0):
    rng = np.random.default_rng(seed)
    world = cl.GridWorld(rows, cols, rng.normal(0, 3, (rows, cols, 4)).round(1), slip=slip,
                         terminals=terminals, max_steps=None)
    for _ in range(walls):
        world.set_wall((int(rng.integers(rows)), int(rng.integers(cols))), int(rng.integers(4)))
    return world


def transition_matrix(model):
    """Dense P (S, 4, S) of a TabularModel."""
    n = model.n_states
    P = np.zeros((n, 4, n))
    s, a, k = np.indices(model.next_states.shape)
    np.add.at(P, (s, a, model.next_states), model.probs)
    return P


def policy_values(model, policy, gamma):
    """V of a fixed policy, exactly: solve (I − γ P_π) V = R_π (terminal states: V = 0)."""
    n = model.n_states
    P = transition_matrix(model)[np.arange(n), policy]
    R = model.rewards[np.arange(n), policy]
    live = ~model.terminal
    A = np.eye(n) - gamma * P * live[:, None]
    A[model.terminal] = np.eye(n)[model.terminal]
    return np.linalg.solve(A, np.where(live, R, 0.0))


def to_mdptoolbox(model):
    """P (A, S, S) and R (S, A) for pymdptoolbox; terminal states become absorbing with reward 0."""
    n = model.n_states
    P = transition_matrix(model)
    R = np.where(model.valid, model.rewards, IMPOSSIBLE)
    P[~model.valid] = np.eye(n)[np.nonzero(~model.valid)[0]]
    P[model.terminal] = np.eye(n)[model.terminal][:, None, :]
    R[model.terminal] = 0.0
    return P.transpose(1, 0, 2), R


WORLDS = [
    pytest.param(dict(seed=0), id="deterministic"),
    pytest.param(dict(seed=1, slip=0.3), id="slippery"),
    pytest.param(dict(seed=2, slip=0.5, terminals=["D2", "A1"]), id="slippery-terminals"),
    pytest.param(dict(seed=3, walls=5), id="walls"),
    pytest.param(dict(seed=4, rows=1, cols=5, slip=0.1), id="corridor"),
]


@pytest.mark.parametrize("kwargs", WORLDS)
@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
def test_value_iteration_solves_the_bellman_equation_of_its_greedy_policy(kwargs, gamma):
    world = random_world(**kwargs)
    model = world.model()
    V, Q = cl.value_iteration(world, gamma=gamma, theta=1e-12)
    greedy = np.where(model.valid, Q, -np.inf).argmax(axis=1)
    assert np.allclose(V, policy_values(model, greedy, gamma), atol=1e-8)
    # and no other action improves on it (V is optimal, not just consistent)
    assert np.allclose(Q[model.valid], bellman_backup(model, V, gamma)[model.valid], atol=1e-8)
    assert np.all(V[model.terminal] == 0)


def random_model(seed, n=30, k=3, shared=False):
    """A model with ``k`` random outcomes per (s, a), the same states for every action if ``shared``."""
    rng = np.random.default_rng(seed)
    next_states = rng.integers(0, n, (n, 1 if shared else 4, k)).repeat(4 if shared else 1, axis=1)
    probs = rng.random((n, 4, k))
    valid = rng.random((n, 4)) < 0.8
    valid[0] = False  # a state without a possible action
    terminal = np.zeros(n, bool)
    terminal[1] = True
    return cl.TabularModel(next_states=next_states, probs=probs / probs.sum(-1, keepdims=True),
                           rewards=rng.normal(0, 2, (n, 4)), valid=valid, terminal=terminal)


@pytest.mark.parametrize("shared", [False, True], ids=["outcomes-per-action", "shared-outcomes"])
@pytest.mark.parametrize("k", [1, 3])
def test_a_sweep_is_the_bellman_update_written_with_a_dense_matrix(k, shared):
    """The fast sweep's layouts (action-major, shared outcomes) change nothing in Q or V."""
    model = random_model(seed=k, k=k, shared=shared)
    V = np.random.default_rng(9).normal(0, 5, model.n_states)
    expected_Q = model.rewards + 0.9 * transition_matrix(model) @ V
    Q = bellman_backup(model, V, 0.9)
    assert Q.shape == (model.n_states, 4)
    assert np.allclose(Q[model.valid], expected_Q[model.valid]) and np.all(Q[~model.valid] == -np.inf)
    expected_V = np.where(model.valid, expected_Q, -np.inf).max(axis=1)
    expected_V[~model.valid.any(axis=1) | model.terminal] = 0.0
    assert np.allclose(state_values(model, Q), expected_V)
    sweep = next(value_iteration_sweeps(model, 0.9, V0=V))
    assert np.allclose(sweep.V, expected_V) and np.allclose(sweep.Q[model.valid], expected_Q[model.valid])


@pytest.mark.parametrize("kwargs", WORLDS)
@pytest.mark.parametrize("gamma", [0.5, 0.9])
def test_value_iteration_agrees_with_pymdptoolbox(kwargs, gamma):
    world = random_world(**kwargs)
    P, R = to_mdptoolbox(world.model())
    exact = mdp.PolicyIteration(P, R, gamma, max_iter=1000)
    exact.run()
    iterative = mdp.ValueIteration(P, R, gamma, epsilon=1e-12, max_iter=100_000)
    iterative.run()
    V, Q = cl.value_iteration(world, gamma=gamma, theta=1e-12)
    assert np.allclose(V, exact.V, atol=1e-6)
    assert np.allclose(V, iterative.V, atol=1e-6)
    assert np.allclose(Q.max(axis=1)[~world.model().terminal], np.array(exact.V)[~world.model().terminal],
                       atol=1e-6)


def test_the_recorded_robot_plans_the_known_best_gait():
    world = cl.recorded_robot()
    V, Q = cl.value_iteration(world, 0.9)
    assert str(cl.greedy_cycle(Q, world, start="A3")) == "A3 → B3 → B4 → A4 → A3: 5.75 per step"
    P, R = to_mdptoolbox(world.model())
    exact = mdp.PolicyIteration(P, R, 0.9)
    exact.run()
    assert np.allclose(V, exact.V, atol=1e-6)


def test_gamma_one_works_with_terminal_cells():
    rewards = np.full((1, 4, 4), -1.0)
    world = cl.GridWorld(1, 4, rewards, terminals=["D0"], max_steps=None)
    V, _ = cl.value_iteration(world, gamma=1.0)
    assert list(V) == [-3.0, -2.0, -1.0, 0.0]  # steps to the goal


def test_gamma_one_without_terminal_cells_is_refused():
    with pytest.raises(ValueError, match="gamma must be less than 1 for a world without terminal states"):
        cl.value_iteration(cl.recorded_robot(), gamma=1.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"gamma": 1.5}, "gamma must be between 0 and 1, got 1.5"),
    ({"gamma": "high"}, "gamma must be a number"),
    ({"theta": 0}, "theta must be greater than 0"),
    ({"max_sweeps": 0}, "max_sweeps must be at least 1"),
])
def test_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.value_iteration(random_world(0), **kwargs)


def test_not_a_world():
    with pytest.raises(ValueError, match="expected a GridWorld, CrawlerSim or TabularModel"):
        cl.value_iteration("the robot")


def test_giving_up_after_max_sweeps_warns():
    with pytest.warns(RuntimeWarning, match="stopped after 3 sweeps"):
        cl.value_iteration(random_world(0), gamma=0.99, max_sweeps=3)


def test_sweeps_contract_by_gamma_and_are_recorded():
    history = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cl.value_iteration(random_world(1, slip=0.2), gamma=0.8, theta=1e-10, history=history)
    residuals = np.array([sweep.residual for sweep in history])
    assert [sweep.index for sweep in history] == list(range(1, len(history) + 1))
    assert np.all(residuals[1:] <= 0.8 * residuals[:-1] + 1e-12)
    assert residuals[-1] < 1e-10 <= residuals[-2]


def test_sweeps_from_a_warm_start():
    world = random_world(2)
    V, _ = cl.value_iteration(world, gamma=0.9, theta=1e-12)
    first = next(cl.value_iteration_sweeps(world, 0.9, V0=V))
    assert first.residual < 1e-10
    cold = next(cl.value_iteration_sweeps(world, 0.9))
    assert np.allclose(cold.V, state_values(world.model(), world.model().rewards))


def test_impossible_moves_get_minus_infinity():
    world = random_world(0)
    _, Q = cl.value_iteration(world)
    assert np.all(np.isneginf(Q[~world.valid])) and np.all(np.isfinite(Q[world.valid]))


def test_model_of_accepts_worlds_and_models():
    world = random_world(0)
    model = world.model()
    assert model_of(model) is model
    assert np.array_equal(model_of(world).rewards, model.rewards)
