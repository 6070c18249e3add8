"""The written contracts between the parts of a run: what a policy, an observer and a
world must offer. The :class:`~crawlerlib.learning.agent.Agent` and the
:class:`~crawlerlib.learning.experiment.Experiment` check parts against these
instead of probing for single attributes, so a part that would fail on its first
step is refused when the run is built, with a message that says what is missing.

Any object with the right methods fits (no base class needed); crawlerlib's
policies, learners and worlds all do. ``isinstance(x, Policy)`` tests one.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Policy(Protocol):
    """Chooses actions. :class:`crawlerlib.learning.policies.Policy` is the usual base."""

    def select(self, state: Any, mask: Any = None) -> int:
        """Draw an action for ``state`` among the possible ones (``mask``: true where possible)."""

    def plan_next(self, state: Any, mask: Any = None) -> tuple[int, bool]:
        """The next action chosen early for an on-policy learner, and whether it is final."""

    def after_step(self) -> None:
        """Called once after every step (a decaying ε shrinks here)."""

    def parameters(self) -> dict[str, float]:
        """The parameters worth logging at each step, e.g. ``{"epsilon": 0.1}`` (may be empty)."""


@runtime_checkable
class Observer(Protocol):
    """Learns from what happens: told every transition, returns its TD error (or ``None``)."""

    def observe(self, transition: Any) -> float | None:
        """Learn from one step."""


@runtime_checkable
class EpisodeObserver(Observer, Protocol):
    """An observer that must hear when an episode starts (eligibility traces are cleared)."""

    def begin_episode(self) -> None:
        """Forget what belongs to the previous episode."""


@runtime_checkable
class Environment(Protocol):
    """A Gymnasium environment: ``reset(seed=...) -> (obs, info)`` and
    ``step(action) -> (obs, reward, terminated, truncated, info)``."""

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        """Start an episode."""

    def step(self, action: int) -> tuple:
        """Take one action."""


@runtime_checkable
class TabularWorld(Environment, Protocol):
    """A grid-shaped environment: ``rows × cols`` cells, state ``row * cols + col``, and the
    possible moves ``valid`` (``rows * cols × 4``). Q-tables are made for one."""

    rows: int
    cols: int
    valid: Any


@lru_cache(maxsize=256)
def hears_episodes(kind: type) -> bool:
    """Whether observers of this class have ``begin_episode`` (cached: asked every episode)."""
    return callable(getattr(kind, "begin_episode", None))


def missing(part: object, contract: type) -> list[str]:
    """The methods or attributes of ``contract`` that ``part`` lacks (for messages)."""
    names: set[str] = set()
    for base in contract.__mro__:
        if base is not Protocol and getattr(base, "_is_protocol", False):
            names |= {n for n in (*vars(base), *getattr(base, "__annotations__", {}))
                      if not n.startswith("_")}
    return sorted(n for n in names if not hasattr(part, n))
