"""Lesson 03's loop check passes the right loop and names each classic mistake."""

from __future__ import annotations

import numpy as np
import pytest

from crawlerlib.lessons import checks
from crawlerlib.lessons.loop_check import check_learning_loop


def make_learn(*, choose="right", target="right", sign=1.0, use_alpha=True, use_gamma=True):
    def learn(env, Q, steps, alpha, gamma, epsilon, rng):
        state, info = env.reset()
        rewards = []
        for _ in range(steps):
            possible = np.flatnonzero(info["action_mask"])
            explore = rng.random() < epsilon
            if choose == "inverted":
                explore = not explore
            elif choose == "never":
                explore = False
            elif choose == "always":
                explore = True
            if explore:
                action = int(rng.choice(possible))
            elif choose == "argmax all":
                action = int(np.argmax(Q[state]))
            else:
                action = int(possible[np.argmax(Q[state, possible])])
            next_state, reward, terminated, truncated, info = env.step(action)
            next_possible = np.flatnonzero(info["action_mask"])
            best_next = Q[next_state].max() if target == "all four" else Q[next_state, next_possible].max()
            target_value = reward + (gamma if use_gamma else 1.0) * best_next
            delta = sign * (target_value - Q[state, action])
            Q[state, action] += (alpha if use_alpha else 1.0) * delta
            rewards.append(reward)
            state = next_state
        return rewards
    return learn


def make_walk(*, learns=False, explores=False):
    def walk(env, Q, steps):
        state, info = env.reset()
        rng = np.random.default_rng(0)
        rewards = []
        for _ in range(steps):
            possible = np.flatnonzero(info["action_mask"])
            action = int(rng.choice(possible)) if explores else int(possible[np.argmax(Q[state, possible])])
            next_state, reward, _, _, info = env.step(action)
            if learns:
                Q[state, action] += 0.5 * (reward - Q[state, action])
            rewards.append(reward)
            state = next_state
        return rewards
    return walk


RIGHT_LEARN, RIGHT_WALK = make_learn(), make_walk()


def run(capsys, learn, walk=RIGHT_WALK):
    ok = check_learning_loop(learn, walk)
    return ok, capsys.readouterr().out


def test_the_right_loop_passes(capsys):
    ok, out = run(capsys, RIGHT_LEARN)
    assert ok and out.startswith(checks.PASS), out


def test_stubs_are_not_done(capsys):
    def stub(*args):
        raise NotImplementedError

    ok, out = run(capsys, stub)
    assert not ok and out.startswith(checks.TODO)
    ok, out = run(capsys, RIGHT_LEARN, stub)
    assert not ok and out.startswith(checks.TODO)
    ok, out = run(capsys, lambda *a: None)
    assert not ok and "not done yet" in out


@pytest.mark.parametrize("learn, words", [
    (make_learn(target="all four"), "max over all four entries"),
    (make_learn(sign=-1.0), "wrong sign"),
    (make_learn(use_alpha=False), "learning rate"),
    (make_learn(use_gamma=False), "not discounted"),
    (make_learn(choose="argmax all"), "not possible there"),
    (make_learn(choose="inverted"), "wrong way round"),
    (make_learn(choose="never"), "never explores"),
    (make_learn(choose="always"), "always explores"),
    (lambda env, Q, steps, *a: [0.0] * steps, "rewards -1, -2"),
    (lambda env, Q, steps, *a: 5, "list of 40 rewards"),
])
def test_each_classic_mistake_is_named(capsys, learn, words):
    ok, out = run(capsys, learn)
    assert not ok and out.startswith(checks.FAIL), out
    assert words in out, out


@pytest.mark.parametrize("walk, words", [(make_walk(learns=True), "changed Q"),
                                         (make_walk(explores=True), "walk greedily")])
def test_the_walk_must_be_greedy_with_learning_off(capsys, walk, words):
    ok, out = run(capsys, RIGHT_LEARN, walk)
    assert not ok and words in out, out


def test_the_all_four_mistake_is_invisible_when_some_possible_move_is_positive():
    """Why the check needs its all-negative world: with Q ≥ 0 both maxima agree."""
    Q = np.array([[0.0, 0.0, 0.0, 1.5]])
    possible = np.array([2, 3])
    assert Q[0].max() == Q[0, possible].max()
    Q = np.array([[0.0, 0.0, -1.0, -0.5]])
    assert Q[0].max() != Q[0, possible].max()


def test_the_library_versions_that_later_cells_fall_back_on_pass(capsys):
    from crawlerlib.lessons.loop_check import reference_learn, reference_walk

    ok, out = run(capsys, reference_learn, reference_walk)
    assert ok, out
