"""Summaries of experiments over many seeds, as text the lessons print (and nbval pins).

A lesson's claim ("a large α with noisy rewards leaves the best gait more often")
is shown as a small table over seeds, computed from a
:func:`~crawlerlib.learning.batch.batch_run` result; the same numbers are
asserted with more seeds in ``tests/notebooks/test_lesson_claims.py``.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from crawlerlib.learning.evaluation import best_gait
from crawlerlib.learning.helpers import q_values
from crawlerlib.lessons.scratch import forget_scratch_folders, scratch_folder  # noqa: F401 (re-exported)


def progress(iterable, total: int | None = None, desc: str | None = None):
    """``iterable`` with a progress bar (tqdm), or plain if tqdm is missing."""
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is in environment.txt
        return iterable
    return tqdm(iterable, total=total, desc=desc)


def gait_scores(result, world=None) -> np.ndarray:
    """Reward per step of each run's final greedy gait."""
    return np.array([g.reward_per_step for g in result.greedy_gaits(world)])


def summary(result, world=None, last: int = 100, tol: float = 1e-9) -> dict:
    """What a group of runs learned: counts and means (see :func:`sweep_table`)."""
    world = result.world if world is None else world
    best = best_gait(world).reward_per_step
    scores = gait_scores(result, world)
    out = {
        "runs": result.runs,
        "best": int(np.sum(scores >= best - tol)),
        "forward": int(np.sum(scores > tol)),
        "gait": float(scores.mean()),
        "reward": float(np.asarray(result.rewards)[:, -last:].mean()),
    }
    if result.gait_rewards is not None:
        out["at_best"] = float(np.mean(result.gait_rewards >= best - tol))
    return out


def sweep_table(result, by: str | None = None, *, world=None, last: int = 100,
                show_gait: bool = False) -> str:
    """One line per value of the parameter ``by``: how the runs with that value did.

    Columns: the number of runs; how many end with the best gait (their greedy
    policy walks it) and how many with a forward gait (reward per step > 0);
    the mean reward per step of the final greedy gaits; the mean reward of the
    last ``last`` steps (what the robot earned while still exploring); and, when
    the batch tracked the gait after every step, the share of steps at which
    the greedy gait was the best one.
    """
    groups = [(None, result)] if by is None else \
        [(v, result.select(**{by: v})) for v in np.unique(result.param(by))]
    tracked = result.gait_rewards is not None
    head = [by or "", "runs", "best gait", "forward", "gait/step", f"last {last} steps"]
    head += ["steps at best"] if tracked else []
    rows = []
    for value, group in groups:
        s = summary(group, world, last)
        cells = ["all" if value is None else f"{value:g}", f"{s['runs']}",
                 f"{s['best']} ({s['best'] / s['runs']:.0%})", f"{s['forward'] / s['runs']:.0%}",
                 f"{s['gait']:.2f}", f"{s['reward']:.2f}"]
        cells += [f"{s['at_best']:.0%}"] if tracked else []
        gait = None
        if show_gait:
            common, count = Counter(str(g) for g in group.greedy_gaits(world)).most_common(1)[0]
            gait = f"most common gait ({count} runs): {common}"
        rows.append((cells, gait))
    widths = [max([len(h)] + [len(cells[i]) for cells, _ in rows]) for i, h in enumerate(head)]
    header = columns(head, widths)
    lines = [header, "-" * len(header)]
    for cells, gait in rows:
        lines.append(columns(cells, widths))
        if gait is not None:
            lines.append(" " * (widths[0] + 3) + gait)
    return "\n".join(lines)


def columns(cells: list[str], widths: list[int]) -> str:
    """One line of a table: each cell right-aligned in its column, columns split by ``|``."""
    return " | ".join(cell.rjust(width) for cell, width in zip(cells, widths))


def finite(Q) -> np.ndarray:
    """Planned Q-values with the impossible moves' ``-inf`` replaced by 0 (to start a QTable from)."""
    values = np.asarray(q_values(Q), dtype=float)
    return np.where(np.isfinite(values), values, 0.0)


def race_table(results: dict, steps: int) -> str:
    """Compare learners: ``results`` maps a name to ``(steps_to_best, rewards)``.

    ``steps_to_best`` has one entry per run (``inf`` or ``None``: the run did not
    end with the best gait); ``rewards`` is ``(runs, steps)``. One line per
    learner: the share of runs that found the best gait and kept it, the median
    number of steps they needed, and the mean reward per step over the whole run
    (what learning cost on the way).
    """
    head = f"{'learner':<26} | runs | found best gait | median steps to it | reward/step"
    lines = [head, "-" * len(head)]
    for name, (to_best, rewards) in results.items():
        to_best = np.array([np.inf if s is None else s for s in to_best], dtype=float)
        found = np.isfinite(to_best)
        median = f"{np.median(to_best[found]):>8.0f}" if found.any() else f"{'—':>8}"
        lines.append(f"{name:<26} | {len(to_best):>4} | {found.sum():>4} ({found.mean():>4.0%})    |"
                     f" {median}           | {np.mean(rewards):>8.2f}")
    lines.append(f"(runs of {steps} steps; 'found' = the greedy gait was the best one at the end)")
    return "\n".join(lines)


def race_mean(entry) -> float:
    """The mean reward per step of one :func:`race_table` entry ``(steps_to_best, rewards)``."""
    return float(np.mean(entry[1]))


def episode_lengths(history) -> list[int]:
    """The number of steps of each episode in an experiment's history."""
    counts = Counter(history.episode)
    return [counts[e] for e in sorted(counts)]
