"""The agent: a policy that acts, and observers that learn from what happens.

This is the Teachingbox design the paper's Algorithm 2 uses: the agent only
chooses actions; learners are *observers* told about every transition. So one
agent can feed several learners, a human trainer can drive while Q-learning
watches, and a recorded history can be replayed into a learner later.

An observer is any object with ``observe(transition) -> float | None`` (the
TD error, if it has one). It may also have ``begin_episode()`` (clear
eligibility traces) and ``needs_next_action = True`` (on-policy learners such
as SARSA, which need the next action before they update). The contracts are
written down in :mod:`crawlerlib.learning.contracts`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from crawlerlib.learning import contracts
from crawlerlib.learning.matching import check_same_world, tables_of


@dataclass(slots=True)  # slots: quicker to make and to read, and one is made every step
class Transition:
    """One step of experience: in ``state`` the agent did ``action`` and got ``reward``.

    ``next_action`` is the action the agent will take next (known only for
    on-policy learners, else ``None``); ``next_mask`` the possible actions there.
    """

    state: Any
    action: int
    reward: float
    next_state: Any
    terminated: bool = False
    truncated: bool = False
    next_action: int | None = None
    next_mask: np.ndarray | None = None
    info: dict = field(default_factory=dict)


class Agent:
    """Chooses actions with ``policy`` and tells every observer what happened.

    Args:
        policy: any :class:`~crawlerlib.learning.policies.Policy`; it may be
            replaced between two steps (``agent.policy = ...``).
    """

    def __init__(self, policy) -> None:
        if not isinstance(policy, contracts.Policy):
            lacks = ", ".join(contracts.missing(policy, contracts.Policy))
            raise ValueError(f"policy must be a crawlerlib policy, e.g. cl.EpsilonGreedy(Q, "
                             f"epsilon=0.1); got {policy!r}, which has no {lacks} (see "
                             f"crawlerlib.learning.contracts.Policy)")
        self.policy = policy
        self.observers: list = []
        self.state = None
        self.mask = None
        self._next_action: int | None = None

    def add_observer(self, observer) -> None:
        """Attach a learner (anything with ``observe(transition)``).

        Raises:
            ValueError: it has no ``observe``, or it learns into a Q-table of another
                world than the policy's (another size or other possible moves).
        """
        if not isinstance(observer, contracts.Observer):
            raise ValueError(f"an observer needs an observe(transition) method, got {observer!r}")
        learner = f"the Q-table of the learner {type(observer).__name__}"
        for name, table in tables_of(self):
            check_same_world(getattr(observer, "Q", None), learner, table, name)
        self.observers.append(observer)

    def remove_observer(self, observer) -> None:
        self.observers.remove(observer)

    def begin_episode(self, state, info: dict | None = None) -> None:
        """Start an episode in ``state`` (what ``env.reset()`` returned)."""
        self.state = state
        self.mask = (info or {}).get("action_mask")
        self._next_action = None
        for observer in self.observers:
            if contracts.hears_episodes(type(observer)):
                observer.begin_episode()

    def choose_action(self) -> int:
        """The action for the current state (chosen once, then remembered)."""
        if self._next_action is None:
            self._next_action = int(self.policy.select(self.state, self.mask))
        return self._next_action

    def step(self, env) -> tuple[Transition, float | None]:
        """Act once in ``env``, let the observers learn, and return ``(transition, td_error)``."""
        if self.state is None:
            raise RuntimeError("call agent.begin_episode(*env.reset()) before the first step")
        action = self.choose_action()
        next_state, reward, terminated, truncated, info = env.step(action)
        next_mask = info.get("action_mask")
        next_action, committed = None, False
        if not terminated and self._needs_next_action():
            next_action, committed = self.policy.plan_next(next_state, next_mask)
        transition = Transition(self.state, action, reward, next_state, terminated, truncated,
                                next_action, next_mask, info)
        td_error = self.tell(transition)
        self.policy.after_step()
        self.state, self.mask = next_state, next_mask
        self._next_action = next_action if committed else None
        return transition, td_error

    def _needs_next_action(self) -> bool:
        """True if an observer is on-policy (a plain loop: quicker than ``any()`` over a generator)."""
        for observer in self.observers:
            if getattr(observer, "needs_next_action", False):
                return True
        return False

    def forget_next_action(self) -> None:
        """Choose the next action afresh (after the policy or the learners changed)."""
        self._next_action = None

    def tell(self, transition: Transition) -> float | None:
        """Pass a transition to every observer; return the first TD error reported."""
        td_error = None
        for observer in self.observers:
            result = observer.observe(transition)
            if td_error is None and result is not None:
                td_error = float(result)
        return td_error
