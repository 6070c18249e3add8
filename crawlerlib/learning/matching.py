"""Checks that the parts of a run belong to the same world, made when the run is built.

A Q-table made for a 5 × 5 world used on a 6 × 6 one failed deep inside a run
with numpy's ``IndexError``; a table made before walls were added kept offering
the walled-off moves. The :class:`~crawlerlib.learning.agent.Agent`, the
:class:`~crawlerlib.learning.experiment.Experiment` and the learners call these
checks when they are put together, so the mistake shows at once, in words.

Only grid-shaped parts are checked (anything with ``rows``, ``cols`` and
``valid``); the linear approximators of lesson 07 have no grid and pass.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np

from crawlerlib.worlds.actions import N_ACTIONS, Action
from crawlerlib.worlds.labels import cell_label


def grid_of(part) -> tuple[int, int, np.ndarray] | None:
    """``(rows, cols, valid)`` of a Q-table or a grid world, or ``None`` if it has no grid."""
    rows, cols, valid = (getattr(part, name, None) for name in ("rows", "cols", "valid"))
    if not (isinstance(rows, Integral) and isinstance(cols, Integral)) or valid is None:
        return None
    rows, cols = int(rows), int(cols)
    try:
        return rows, cols, np.asarray(valid, dtype=bool).reshape(rows * cols, N_ACTIONS)
    except ValueError:
        return None


def check_same_world(table, table_name: str, other, other_name: str) -> None:
    """Refuse ``table`` if ``other`` (a world or another table) has another grid or other moves.

    Raises:
        ValueError: naming both parts, both sizes or the first move they disagree on,
            and what to do.
    """
    mine, theirs = grid_of(table), grid_of(other)
    if mine is None or theirs is None:
        return
    fix = "make the Q-table for it with cl.QTable(env)"
    if mine[:2] != theirs[:2]:
        raise ValueError(f"{table_name} is for a {mine[0]} × {mine[1]} world, but {other_name} "
                         f"is {theirs[0]} × {theirs[1]}: {fix}")
    differ = np.argwhere(mine[2] != theirs[2])
    if len(differ):
        state, action = (int(i) for i in differ[0])
        where = f"{Action(action).name} from {cell_label(*divmod(state, mine[1]))}"
        yes, no = (table_name, other_name) if mine[2][state, action] else (other_name, table_name)
        raise ValueError(f"{table_name} allows other moves than {other_name} (other walls or "
                         f"limits; {len(differ)} moves differ): {where} is possible in {yes} "
                         f"but not in {no}; {fix}")


def tables_of(agent) -> list[tuple[str, object]]:
    """The Q-tables an agent's policy reads and its learners write, with a name for each."""
    policy = agent.policy
    found = [(f"the Q-table of the policy {type(policy).__name__}", getattr(policy, "values", None))]
    fallback = getattr(policy, "fallback", None)
    if fallback is not None:
        found.append((f"the Q-table of the fallback policy {type(fallback).__name__}",
                      getattr(fallback, "values", None)))
    for observer in agent.observers:
        found.append((f"the Q-table of the learner {type(observer).__name__}",
                      getattr(observer, "Q", None)))
    return [(name, table) for name, table in found if grid_of(table) is not None]


def check_agent_fits(agent, env) -> None:
    """Refuse an environment whose grid or moves differ from the agent's Q-tables."""
    env_name = f"the environment {env!r}"
    for name, table in tables_of(agent):
        check_same_world(table, name, env, env_name)
