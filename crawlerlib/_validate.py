"""Checks for parameters where they enter, with messages written for students.

Every public constructor and setter calls one of these, so a wrong value fails
at once with a message that names the parameter, the value and what is allowed
("epsilon must be between 0 and 1, got 1.5") instead of failing later, deep in
a learning loop.
"""

from __future__ import annotations

import math
import operator
from numbers import Integral, Real


def check_number(
    name: str,
    value: object,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float if it is a finite number within the bounds.

    Args:
        name: the parameter's name, used in the message.
        value: what the caller passed.
        low, high: the bounds (``None`` for no bound).
        low_open, high_open: exclude the bound itself.

    Raises:
        ValueError: naming the parameter, its value and the allowed range.
    """
    if isinstance(value, bool) or not isinstance(value, Real) or math.isnan(float(value)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    number = float(value)
    too_low = low is not None and (number <= low if low_open else number < low)
    too_high = high is not None and (number >= high if high_open else number > high)
    if too_low or too_high or (low is None and high is None and not math.isfinite(number)):
        raise ValueError(f"{name} must be {_describe(low, high, low_open, high_open)}, got {value!r}")
    return number


def check_int(name: str, value: object, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int if it is a whole number within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be {_describe(low, high, False, False)}, got {value!r}")
    return int(value)


def check_choice(name: str, value: object, allowed: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``allowed``."""
    if value not in allowed:
        options = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value  # type: ignore[return-value]


def _describe(low, high, low_open, high_open) -> str:
    if low is not None and high is not None:
        if not low_open and not high_open:
            return f"between {_fmt(low)} and {_fmt(high)}"
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        return f"in {left}{_fmt(low)}, {_fmt(high)}{right}"
    if low is not None:
        return f"greater than {_fmt(low)}" if low_open else f"at least {_fmt(low)}"
    if high is not None:
        return f"less than {_fmt(high)}" if high_open else f"at most {_fmt(high)}"
    return "a finite number"


def _fmt(x: float) -> str:
    return f"{x:g}"


def checked_property(name: str, low: float | None = None, high: float | None = None, *,
                     low_open: bool = False, high_open: bool = False) -> property:
    """A property whose every assignment goes through :func:`check_number`.

    Learners and policies use it for α, γ, λ, ε and the temperature, so a slider
    may change them between two steps and a wrong value still fails at once::

        class QLearning:
            alpha = checked_property("alpha", 0, 1, low_open=True)
    """
    attr = "_" + name

    def setter(self, value) -> None:
        setattr(self, attr, check_number(name, value, low, high,
                                         low_open=low_open, high_open=high_open))

    return property(operator.attrgetter(attr), setter)  # attrgetter: no Python call per read


def short_repr(value: object, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages about values that may come
    from a hostile file (a huge string, or an int too long for Python to print)."""
    try:
        text = repr(value)
    except ValueError:  # int beyond sys.get_int_max_str_digits()
        return "a number with thousands of digits"
    return text if len(text) <= limit else text[: limit - 1] + "…"
