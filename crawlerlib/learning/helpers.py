"""Small helpers every layer shares, each written once here (numpy only, no other import).

- :class:`Range`: the values a parameter may take (the learners' and policies' ranges);
- :func:`q_values`: the ``(S, 4)`` action values of a QTable, or an array as it is;
- :func:`greedy_mask`: which possible actions have the highest value, for whole tables;
- :func:`by_action` and :func:`first_best`: a reduction and an argmax over the four
  actions of many states at once;
- :func:`running_mean`: the mean of the last ``window`` values at every step.

The learners, ``batch_run``, the evaluation, the drawings and the lessons use these
instead of their own copies, so a fix (a tie, an empty curve) lands everywhere at once.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np

from crawlerlib._validate import check_int, check_number, checked_property


class Range(NamedTuple):
    """The values a parameter may take: ``low`` to ``high`` (``None``: no bound), each end
    excluded if it is open; ``shown`` are the ends a slider shows (inside the range)."""

    low: float | None
    high: float | None
    low_open: bool = False
    high_open: bool = False
    shown: tuple[float, float] | None = None

    def check(self, name: str, value: object) -> float:
        """``value`` as a float, or a ValueError naming ``name``, the value and this range."""
        return check_number(name, value, self.low, self.high, low_open=self.low_open,
                            high_open=self.high_open)

    def attribute(self, name: str) -> property:
        """A property checked against this range on every assignment."""
        return checked_property(name, self.low, self.high, low_open=self.low_open,
                                high_open=self.high_open)


def q_values(Q: Any) -> Any:
    """The ``(S, 4)`` array of action values of a QTable (its ``values``), or ``Q`` itself
    if it is already an array (value iteration's result, a batch run's table)."""
    return Q.values if hasattr(Q, "values") else Q


def by_action(ufunc: np.ufunc, values: np.ndarray) -> np.ndarray:
    """``ufunc`` over the last axis (the actions), e.g. ``by_action(np.maximum, Q)``, the
    best value of every state.

    The same as ``ufunc.reduce(values, axis=-1)``, but numpy reduces a short last axis
    slowly, one row at a time; combining the four action columns element-wise is many
    times quicker on a table of many states (batch runs and value iteration need that).
    """
    return functools.reduce(ufunc, (values[..., a] for a in range(values.shape[-1])))


def first_best(values: np.ndarray) -> np.ndarray:
    """The index of the largest value along the last axis, the first one on a tie: the
    same as ``values.argmax(axis=-1)`` (for numbers, not NaN), quicker for the same reason
    as :func:`by_action`."""
    best, index = values[..., 0], np.zeros(values.shape[:-1], dtype=np.intp)
    for a in range(1, values.shape[-1]):
        column = values[..., a]
        index = np.where(column > best, a, index)  # strictly larger: the first best stays
        best = np.maximum(best, column)
    return index


def greedy_mask(values: Any, valid: Any = None, *, tol: float = 0.0) -> np.ndarray:
    """Bool ``(..., 4)``: true for the possible actions whose value is the highest of their
    state (several on a tie; within ``tol`` of it, if given).

    Args:
        values: action values ``(..., 4)`` (a QTable, or an array of any leading shape).
        valid: true where an action is possible, the same shape (default: all are).
        tol: how far below the best value an action still counts as best.
    """
    values = np.asarray(q_values(values), dtype=float)
    if valid is None:
        top = by_action(np.maximum, values)[..., None]
        return values >= top - tol if tol else values == top
    valid = np.asarray(valid, dtype=bool)
    candidates = np.where(valid, values, -np.inf)
    top = by_action(np.maximum, candidates)[..., None]
    return valid & (candidates >= top - tol if tol else candidates == top)


def running_mean(values: Any, window: int, *, axis: int = -1, partial: bool = True) -> np.ndarray:
    """The mean of the last ``window`` values at every step, along ``axis``.

    Args:
        values: a curve (or several, e.g. ``(runs, steps)``).
        window: how many values each mean takes, at least 1.
        partial: True: one mean per value, over fewer values at the start (a curve as long
            as its input); False: only the full windows (``window - 1`` fewer means).
    """
    window = check_int("window", window, 1)
    v = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    n = v.shape[-1]
    if n == 0:
        return np.moveaxis(v, -1, axis)
    sums = np.concatenate([np.zeros(v.shape[:-1] + (1,)), np.cumsum(v, axis=-1)], axis=-1)
    if partial:
        end = np.arange(1, n + 1)
        start = np.maximum(end - window, 0)
    else:
        end = np.arange(window, n + 1)  # empty when the window is longer than the curve
        start = end - window
    means = (sums[..., end] - sums[..., start]) / (end - start)
    return np.moveaxis(means, -1, axis)
