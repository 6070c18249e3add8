"""The shared helpers: Range, q_values, greedy_mask, by_action, first_best, running_mean."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.helpers import Range, by_action, first_best, greedy_mask, q_values, running_mean


def test_q_values_of_a_table_and_of_an_array():
    Q = cl.QTable(cl.GridWorld(2, 2))
    assert q_values(Q) is Q.values
    array = np.zeros((4, 4))
    assert q_values(array) is array


def test_greedy_mask_marks_every_best_possible_action_and_never_an_impossible_one():
    values = np.array([[1.0, 2.0, 2.0, 0.0], [5.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    valid = np.array([[1, 1, 0, 1], [0, 1, 1, 1], [1, 1, 1, 1]], dtype=bool)
    assert greedy_mask(values, valid).tolist() == [[False, True, False, False],
                                                    [False, True, True, True],
                                                    [True, True, True, True]]
    assert greedy_mask(values).tolist()[0] == [False, True, True, False]
    assert greedy_mask(values + [[0, 0, 0, 1.9]], tol=0.2).tolist()[0] == [False, True, True, True]


def test_greedy_mask_works_on_a_batch_of_tables_and_a_qtable():
    rng = np.random.default_rng(0)
    values = rng.integers(0, 3, (5, 6, 4)).astype(float)
    valid = rng.random((6, 4)) < 0.7
    valid[:, 0] = True
    mask = greedy_mask(values, valid)
    for run in range(5):
        for s in range(6):
            best = max(values[run, s, a] for a in range(4) if valid[s, a])
            assert mask[run, s].tolist() == [bool(valid[s, a] and values[run, s, a] == best)
                                             for a in range(4)]
    Q = cl.QTable(cl.GridWorld(2, 2))
    assert greedy_mask(Q, Q.valid).tolist() == Q.valid.tolist()


def test_running_mean_partial_and_full_windows():
    x = np.arange(6.0)
    assert running_mean(x, 3).tolist() == [0.0, 0.5, 1.0, 2.0, 3.0, 4.0]
    assert running_mean(x, 3, partial=False).tolist() == [1.0, 2.0, 3.0, 4.0]
    assert running_mean(x, 1).tolist() == x.tolist()
    assert running_mean(x, 10, partial=False).size == 0
    assert running_mean([], 5).size == 0
    two = running_mean(np.stack([x, 2 * x]), 2, partial=False)
    assert two.tolist() == [[0.5, 1.5, 2.5, 3.5, 4.5], [1.0, 3.0, 5.0, 7.0, 9.0]]
    assert running_mean(np.stack([x, x]).T, 2, axis=0).shape == (6, 2)
    with pytest.raises(ValueError, match="window must be at least 1, got 0"):
        running_mean(x, 0)


def test_a_range_checks_and_makes_a_checked_attribute():
    r = Range(0.0, 1.0, low_open=True)
    assert r.check("alpha", 1) == 1.0
    with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\], got 0"):
        r.check("alpha", 0)

    class Thing:
        alpha = r.attribute("alpha")

    thing = Thing()
    thing.alpha = 0.5
    with pytest.raises(ValueError, match="got 2"):
        thing.alpha = 2
    assert thing.alpha == 0.5


@pytest.mark.parametrize("shape", [(4,), (7, 4), (3, 5, 4), (6, 3)])
def test_by_action_and_first_best_are_numpys_reductions_over_the_last_axis(shape):
    rng = np.random.default_rng(len(shape))
    values = rng.integers(-2, 3, shape).astype(float)  # small integers: many ties
    values.flat[::5] = -np.inf  # impossible moves, as value iteration marks them
    assert np.array_equal(by_action(np.maximum, values), values.max(axis=-1))
    assert np.array_equal(by_action(np.add, np.nan_to_num(values)), np.nan_to_num(values).sum(axis=-1))
    assert np.array_equal(first_best(values), values.argmax(axis=-1))  # the first best on a tie
    flags = values > 0
    assert np.array_equal(by_action(np.logical_or, flags), flags.any(axis=-1))
