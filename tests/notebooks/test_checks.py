"""Each lesson check passes a right answer, says "not done yet" to a stub, and catches
each classic bug with the hint meant for it."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import checks


def run(capsys, check, *args):
    ok = check(*args)
    return ok, capsys.readouterr().out


def stub(*args):
    raise NotImplementedError("your code here")


def assert_fails(capsys, check, fn, *hint_words):
    ok, out = run(capsys, check, fn)
    assert not ok, out
    assert out.startswith(checks.FAIL), out
    for word in hint_words:
        assert word in out, f"{word!r} not in:\n{out}"
    return out


def assert_not_done(capsys, check, fn=stub):
    ok, out = run(capsys, check, fn)
    assert not ok
    assert out.startswith(checks.TODO) and "not done yet" in out, out


# --- state_index ---------------------------------------------------------------------------


def test_state_index(capsys):
    ok, out = run(capsys, checks.check_state_index, lambda r, c, rows, cols: r * cols + c)
    assert ok and out.startswith(checks.PASS)
    assert_not_done(capsys, checks.check_state_index)
    assert_not_done(capsys, checks.check_state_index, lambda *a: None)
    assert_fails(capsys, checks.check_state_index, lambda r, c, rows, cols: c * cols + r, "swapped row")
    assert_fails(capsys, checks.check_state_index, lambda r, c, rows, cols: r * rows + c, "*columns*")
    assert_fails(capsys, checks.check_state_index, lambda r, c, rows, cols: 1 / 0, "ZeroDivisionError")


# --- gait ----------------------------------------------------------------------------------


def test_gait():
    world = cl.recorded_robot()
    A = cl.Action
    assert checks.check_gait([A.RIGHT, A.DOWN, A.LEFT, A.UP], world)
    assert checks.check_gait(["right", "down", "left", "up"], world)
    assert not checks.check_gait(None, world)
    assert not checks.check_gait([A.RIGHT, A.DOWN], world)            # not a cycle
    assert not checks.check_gait([A.UP, A.RIGHT, A.DOWN, A.LEFT], world)  # backwards: negative
    assert not checks.check_gait([A.DOWN, A.DOWN], world)            # DOWN from A4 impossible
    assert not checks.check_gait(["jump"], world)


def test_gait_hints(capsys):
    world = cl.recorded_robot()
    A = cl.Action
    _, out = run(capsys, checks.check_gait, [A.DOWN, A.DOWN], world)
    assert "not possible in A4" in out and "UP lowers the row" in out
    _, out = run(capsys, checks.check_gait, [A.UP, A.RIGHT, A.DOWN, A.LEFT], world)
    assert "does not move the robot forward" in out
    _, out = run(capsys, checks.check_gait, [A.RIGHT, A.DOWN, A.LEFT, A.UP], world)
    assert "5.75" in out
    ok, out = run(capsys, checks.check_gait, [A.RIGHT, A.DOWN, A.LEFT, A.UP], world, "A3", 6.0)
    assert not ok and "earns no more than 6" in out


# --- bellman_sweep -------------------------------------------------------------------------


def right_sweep(V, rewards, successor, valid, gamma):
    Q = np.where(valid, rewards + gamma * V[successor], -np.inf)
    return Q.max(axis=1)


def in_place(V, rewards, successor, valid, gamma):
    for s in range(len(V)):
        V[s] = max(rewards[s, a] + gamma * V[successor[s, a]] for a in range(4) if valid[s, a])
    return V


BELLMAN_BUGS = {
    "fixed gamma": (lambda V, R, S, M, g: right_sweep(V, R, S, M, 0.9), "gamma = 0.9"),
    "no gamma": (lambda V, R, S, M, g: right_sweep(V, R, S, M, 1.0), "not discounted"),
    "min": (lambda V, R, S, M, g: np.where(M, R + g * V[S], np.inf).min(axis=1), "(min)"),
    "invalid moves": (lambda V, R, S, M, g: (R + g * V[S]).max(axis=1), "impossible moves"),
    "V of s": (lambda V, R, S, M, g: np.where(M, R + g * V[:, None], -np.inf).max(axis=1),
               "*current* state"),
    "returns Q": (lambda V, R, S, M, g: np.where(M, R + g * V[S], -np.inf), "that is Q"),
    "no reward": (lambda V, R, S, M, g: np.where(M, g * V[S], -np.inf).max(axis=1),
                  "left out the reward"),
}


def test_bellman_sweep_passes_and_stubs(capsys):
    ok, out = run(capsys, checks.check_bellman_sweep, right_sweep)
    assert ok, out
    assert_not_done(capsys, checks.check_bellman_sweep)
    assert_not_done(capsys, checks.check_bellman_sweep, lambda *a: None)


def test_an_in_place_gauss_seidel_sweep_is_right_and_named(capsys):
    ok, out = run(capsys, checks.check_bellman_sweep, in_place)
    assert ok and "Gauss–Seidel" in out, out

    def on_a_copy(V, rewards, successor, valid, gamma):
        return in_place(np.array(V, dtype=float), rewards, successor, valid, gamma)

    ok, out = run(capsys, checks.check_bellman_sweep, on_a_copy)
    assert ok and "Gauss–Seidel" in out, out
    ok, out = run(capsys, checks.check_bellman_sweep, right_sweep)
    assert ok and "Gauss–Seidel" not in out


@pytest.mark.parametrize("bug", sorted(BELLMAN_BUGS))
def test_bellman_sweep_catches(capsys, bug):
    fn, hint = BELLMAN_BUGS[bug]
    assert_fails(capsys, checks.check_bellman_sweep, fn, hint)


def test_smallest_gamma(capsys):
    world = cl.recorded_robot()
    best = cl.best_gait(world)
    grid = np.round(np.arange(0, 1, 0.05), 10)
    answer = min(g for g in grid
                 if np.isclose(cl.greedy_cycle(cl.value_iteration(world, g)[1], world).reward_per_step,
                               best.reward_per_step))
    assert checks.check_smallest_gamma(answer, world)
    assert not checks.check_smallest_gamma(answer + 0.05, world)
    assert "smaller" in capsys.readouterr().out
    assert not checks.check_smallest_gamma(answer - 0.05, world)
    assert "near-sighted" in capsys.readouterr().out
    assert not checks.check_smallest_gamma(..., world)
    assert "not done yet" in capsys.readouterr().out


# --- q_update ------------------------------------------------------------------------------


def right_q(Q, s, a, r, s2, alpha, gamma):
    delta = r + gamma * Q[s2].max() - Q[s, a]
    Q[s, a] += alpha * delta
    return delta


def make_q(target):
    def fn(Q, s, a, r, s2, alpha, gamma):
        delta = target(Q, s, a, r, s2, alpha, gamma)
        Q[s, a] += alpha * delta
        return delta
    return fn


TD_BUGS = {
    "sign": (make_q(lambda Q, s, a, r, s2, al, g: Q[s, a] - (r + g * Q[s2].max())), "wrong sign"),
    "fixed gamma": (make_q(lambda Q, s, a, r, s2, al, g: r + 0.9 * Q[s2].max() - Q[s, a]), "gamma = 0.9"),
    "no gamma": (make_q(lambda Q, s, a, r, s2, al, g: r + Q[s2].max() - Q[s, a]), "not discounted"),
    "same action": (make_q(lambda Q, s, a, r, s2, al, g: r + g * Q[s2, a] - Q[s, a]), "Q(s', a)"),
    "current state": (make_q(lambda Q, s, a, r, s2, al, g: r + g * Q[s].max() - Q[s, a]),
                      "current state"),
    "min": (make_q(lambda Q, s, a, r, s2, al, g: r + g * Q[s2].min() - Q[s, a]), "(min)"),
    "no reward": (make_q(lambda Q, s, a, r, s2, al, g: g * Q[s2].max() - Q[s, a]), "left out the reward"),
}


def no_alpha(Q, s, a, r, s2, alpha, gamma):
    delta = r + gamma * Q[s2].max() - Q[s, a]
    Q[s, a] += delta
    return delta


def not_in_place(Q, s, a, r, s2, alpha, gamma):
    delta = r + gamma * Q[s2].max() - Q[s, a]
    q = Q[s, a]
    q += alpha * delta  # a number: Q itself is unchanged
    return delta


def whole_row(Q, s, a, r, s2, alpha, gamma):
    delta = r + gamma * Q[s2].max() - Q[s, a]
    Q[s] += alpha * delta
    return delta


def delta_after(Q, s, a, r, s2, alpha, gamma):
    Q[s, a] += alpha * (r + gamma * Q[s2].max() - Q[s, a])
    return r + gamma * Q[s2].max() - Q[s, a]


def test_td_update_passes_and_stubs(capsys):
    ok, out = run(capsys, checks.check_td_update, right_q)
    assert ok, out
    assert_not_done(capsys, checks.check_td_update)


@pytest.mark.parametrize("bug", sorted(TD_BUGS))
def test_td_update_catches(capsys, bug):
    fn, hint = TD_BUGS[bug]
    assert_fails(capsys, checks.check_td_update, fn, hint)


@pytest.mark.parametrize("fn, hint", [(no_alpha, "learning rate"), (not_in_place, "in place"),
                                      (whole_row, "only the entry"), (delta_after, "first, then update"),
                                      (lambda *a: right_q(*a) and None, "Did you forget `return`")])
def test_td_update_catches_more(capsys, fn, hint):
    ok, out = run(capsys, checks.check_td_update, fn)
    assert not ok and hint in out, out


# --- sarsa_update --------------------------------------------------------------------------


def right_sarsa(Q, s, a, r, s2, a2, alpha, gamma):
    delta = r + gamma * Q[s2, a2] - Q[s, a]
    Q[s, a] += alpha * delta
    return delta


def q_learning_in_sarsa(Q, s, a, r, s2, a2, alpha, gamma):
    delta = r + gamma * Q[s2].max() - Q[s, a]
    Q[s, a] += alpha * delta
    return delta


def sarsa_sign(Q, s, a, r, s2, a2, alpha, gamma):
    delta = Q[s, a] - (r + gamma * Q[s2, a2])
    Q[s, a] += alpha * delta
    return delta


def test_sarsa_update(capsys):
    ok, out = run(capsys, checks.check_sarsa_update, right_sarsa)
    assert ok, out
    assert_not_done(capsys, checks.check_sarsa_update)
    assert_fails(capsys, checks.check_sarsa_update, q_learning_in_sarsa, "Q-learning's target")
    assert_fails(capsys, checks.check_sarsa_update, sarsa_sign, "wrong sign")


# --- epsilon_greedy ------------------------------------------------------------------------


def right_eps(q, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q)))
    return int(np.argmax(q))


def inverted_eps(q, epsilon, rng):
    if rng.random() > epsilon:
        return int(rng.integers(len(q)))
    return int(np.argmax(q))


def always_random(q, epsilon, rng):
    return int(rng.integers(len(q)))


def never_random(q, epsilon, rng):
    return int(np.argmax(q))


def argmin_eps(q, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q)))
    return int(np.argmin(q))


def others_only(q, epsilon, rng):
    best = int(np.argmax(q))
    if rng.random() < epsilon:
        return int(rng.choice([a for a in range(len(q)) if a != best]))
    return best


def global_rng(q, epsilon, rng):
    if np.random.random() < epsilon:
        return int(np.random.randint(len(q)))
    return int(np.argmax(q))


def test_epsilon_greedy_passes(capsys):
    ok, out = run(capsys, checks.check_epsilon_greedy, right_eps)
    assert ok, out
    assert "first" in out  # the note about ties


@pytest.mark.parametrize("fn, hint", [
    (inverted_eps, "wrong way round"), (always_random, "always acts at random"),
    (never_random, "never explores"), (argmin_eps, "argmin"), (others_only, "*all* actions"),
    (global_rng, "rng` you are given"), (lambda q, e, rng: "UP", "action number"),
])
def test_epsilon_greedy_catches(capsys, fn, hint):
    ok, out = run(capsys, checks.check_epsilon_greedy, fn)
    assert not ok and hint in out, out


def test_epsilon_greedy_stub(capsys):
    assert_not_done(capsys, checks.check_epsilon_greedy)


# --- softmax -------------------------------------------------------------------------------


def right_softmax(q, t):
    z = np.exp((q - q.max()) / t)
    return z / z.sum()


@pytest.mark.parametrize("fn, hint", [
    (lambda q, t: np.exp((q - q.max()) * t) / np.exp((q - q.max()) * t).sum(), "you multiplied"),
    (lambda q, t: np.exp(q - q.max()) / np.exp(q - q.max()).sum(), "ignored the temperature"),
    (lambda q, t: np.exp((q - q.max()) / t), "add up to 1"),
    (lambda q, t: np.exp(q / t) / np.exp(q / t).sum(), "overflows"),
    (lambda q, t: int(np.argmax(q)), "not the chosen action"),
])
def test_softmax_catches(capsys, fn, hint):
    with np.errstate(over="ignore", invalid="ignore"):
        ok, out = run(capsys, checks.check_softmax, fn)
    assert not ok and hint in out, out


def test_softmax_passes(capsys):
    assert run(capsys, checks.check_softmax, right_softmax)[0]
    assert_not_done(capsys, checks.check_softmax)


# --- greedy_action -------------------------------------------------------------------------


def test_greedy_action(capsys):
    def right(q, mask):
        return int(np.argmax(np.where(np.asarray(mask) == 1, q, -np.inf)))

    assert run(capsys, checks.check_greedy_action, right)[0]
    assert_not_done(capsys, checks.check_greedy_action)
    assert_fails(capsys, checks.check_greedy_action, lambda q, m: int(np.argmax(q)), "not possible")
    assert_fails(capsys, checks.check_greedy_action, lambda q, m: int(np.argmax(q[m == 1])),
                 "position in that shorter list")


# --- answers -------------------------------------------------------------------------------


def test_check_answer(capsys):
    assert checks.check_answer(0.5, 0.5)
    assert checks.check_answer(" Far ", "far")
    assert not checks.check_answer(..., "far")
    assert "not done yet" in capsys.readouterr().out
    assert not checks.check_answer("near", "far", hints={"near": "look at γ"})
    assert "look at γ" in capsys.readouterr().out


# --- parse_reply ---------------------------------------------------------------------------


def test_parse_reply(capsys):
    def right(frame):
        return frame[2], frame[3], int.from_bytes(frame[4:5], "big", signed=True)

    assert run(capsys, checks.check_parse_reply, right)[0]
    assert_not_done(capsys, checks.check_parse_reply)
    assert_fails(capsys, checks.check_parse_reply, lambda f: (f[2], f[3], f[4]), "*signed* byte")
    assert_fails(capsys, checks.check_parse_reply,
                 lambda f: (f[3], f[2], int.from_bytes(f[4:5], "big", signed=True)), "swapped")
    assert_fails(capsys, checks.check_parse_reply, lambda f: (f[1], f[2], f[3]), "the data start")


# --- linear_value --------------------------------------------------------------------------


def test_linear_value(capsys):
    assert run(capsys, checks.check_linear_value, lambda w, active, a: w[a, active].sum())[0]
    assert_not_done(capsys, checks.check_linear_value)
    assert_fails(capsys, checks.check_linear_value, lambda w, active, a: w[a].sum(), "*all*")
    assert_fails(capsys, checks.check_linear_value, lambda w, active, a: w[a, active].mean(), "averaged")
    assert_fails(capsys, checks.check_linear_value, lambda w, active, a: w[:, active].sum(), "every action")
    assert_fails(capsys, checks.check_linear_value, lambda w, active, a: w[active, a].sum(), "IndexError")


# --- cycle_value (lesson 02) ----------------------------------------------------------------


def right_cycle_value(rewards, gamma):
    once = sum(gamma ** i * r for i, r in enumerate(rewards))
    return once / (1 - gamma ** len(rewards))


@pytest.mark.parametrize("fn, hint", [
    (lambda r, g: sum(r) / len(r) / (1 - g), "ρ / (1 − γ)"),
    (lambda r, g: sum(g ** i * x for i, x in enumerate(r)), "one round only"),
    (lambda r, g: right_cycle_value(r, g) * g, "γ⁰ = 1"),
    (lambda r, g: sum(g ** i * x for i, x in enumerate(r)) / (1 - g), "(1 − γⁿ)"),
])
def test_cycle_value_catches(capsys, fn, hint):
    assert_fails(capsys, checks.check_cycle_value, fn, hint)


def test_cycle_value_passes_and_stubs(capsys):
    ok, out = run(capsys, checks.check_cycle_value, right_cycle_value)
    assert ok, out
    assert_not_done(capsys, checks.check_cycle_value)


def test_cycle_value_agrees_with_value_iteration_on_the_robot():
    robot = cl.recorded_robot()
    best = cl.best_gait(robot)
    for gamma in (0.9, 0.95):
        V, _ = cl.value_iteration(robot, gamma=gamma, theta=1e-10)
        cells = best.cells
        moves = [robot.expected_rewards[robot.state_index(a), cl.lessons.move_between(robot, a, b)]
                 for a, b in zip(cells, cells[1:] + cells[:1])]
        assert np.isclose(right_cycle_value(moves, gamma), V[robot.state_index(cells[0])])
