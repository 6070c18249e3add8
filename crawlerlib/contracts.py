"""The written contracts between crawlerlib's parts, in one place for every layer.

The Protocols themselves live with the learning loop that checks them
(:mod:`crawlerlib.learning.contracts`): :class:`Policy`, :class:`Observer`,
:class:`EpisodeObserver`, :class:`Environment` and :class:`TabularWorld`. This
module names them for the apps (the dashboard, the session) and adds the
helpers the apps need to talk to a part through its contract instead of probing
for single attributes.
"""

from __future__ import annotations

import math
from typing import Any

from crawlerlib.learning.contracts import (
    Environment,
    EpisodeObserver,
    Observer,
    Policy,
    TabularWorld,
    hears_episodes,
    missing,
)
from crawlerlib.learning.helpers import q_values

__all__ = ["Environment", "EpisodeObserver", "Observer", "Policy", "TabularWorld", "hears_episodes",
           "loggable_parameters", "missing", "q_values"]


def loggable_parameters(policy: Any) -> dict[str, float]:
    """The parameters a policy reports for logging (``Policy.parameters()``), e.g. ``{"epsilon": 0.1}``.

    A policy written before the contract had ``parameters()`` may still carry an
    ``epsilon`` attribute: that one is reported, so its history keeps ε. Anything
    else reports nothing (an empty dict), never an error.
    """
    report = getattr(policy, "parameters", None)
    if callable(report):
        return dict(report())
    epsilon = getattr(policy, "epsilon", None)
    if isinstance(epsilon, (int, float)) and not math.isnan(float(epsilon)):
        return {"epsilon": float(epsilon)}
    return {}
