"""Figures for the lessons, with matplotlib: ``ax=None`` in, the axes out.

Every function draws into the axes you give it (or a new figure's) and
returns them, so a lesson can put several plots side by side and a test can
look at what was drawn. Nothing here calls ``savefig`` or ``show``. These are
figures, not animations: the live pictures of the widgets are SVG
(:mod:`crawlerlib.draw`), because matplotlib is too slow to draw every step
and is not safe to use from the dashboard's background thread.

- :func:`q_values` — four Q-values per cell and the greedy arrows (the paper's Fig. 4)
- :func:`value_map` — a heat map of V with the greedy policy's arrows
- :func:`reward_per_step`, :func:`cumulative_reward` — one run's rewards
- :func:`learning_curves` — mean reward per step over seeds, with their spread (``batch_run``)
- :func:`parameter_sweep` — the final reward per step against ε, α or γ
- :func:`pose_strip` — the robot's poses along a move or a gait
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.collections import PolyCollection

from crawlerlib.contracts import q_values as q_values_of
from crawlerlib.draw.charts import running_average
from crawlerlib.draw.grids import best_actions
from crawlerlib.draw.robot import body_outline
from crawlerlib.draw.svg import number
from crawlerlib.worlds.actions import ACTION_DELTAS, N_ACTIONS
from crawlerlib.worlds.labels import column_letters

_CMAP = "RdYlGn"


def _axes(ax, size=(5.0, 4.0)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=size)
    return ax


def _grid_of(world, Q=None) -> tuple[int, int]:
    if world is not None:
        return int(world.rows), int(world.cols)
    return int(Q.rows), int(Q.cols)


def _values(Q) -> np.ndarray:
    return np.asarray(q_values_of(Q), dtype=float)


def _label_grid(ax, rows: int, cols: int) -> None:
    """Column letters on top and row numbers on the left, row 0 at the top (as in the editor)."""
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_xticks(range(cols), [column_letters(c) for c in range(cols)])
    ax.set_yticks(range(rows), [str(r) for r in range(rows)])
    ax.xaxis.tick_top()
    ax.set_aspect("equal")
    ax.tick_params(length=0)
    for r in range(rows + 1):
        ax.axhline(r - 0.5, color="#b0bec5", lw=0.8)
    for c in range(cols + 1):
        ax.axvline(c - 0.5, color="#b0bec5", lw=0.8)


def _valid(world, Q, values) -> np.ndarray:
    if world is not None:
        return np.asarray(world.valid, dtype=bool)
    if hasattr(Q, "valid"):
        return np.asarray(Q.valid, dtype=bool)
    return np.isfinite(values)


def _arrows(ax, best: np.ndarray, cols: int, length: float, **style) -> None:
    """Arrows from the cell centres towards the best actions (``best``: bool ``(S, 4)``)."""
    s, a = np.nonzero(best)
    r, c = np.divmod(s, cols)
    ax.quiver(c - ACTION_DELTAS[a, 1] * length / 2, r - ACTION_DELTAS[a, 0] * length / 2,
              ACTION_DELTAS[a, 1] * length, ACTION_DELTAS[a, 0] * length, angles="xy",
              scale_units="xy", scale=1, **style)


def q_values(Q, world=None, *, ax=None, fmt=number, fontsize: float | None = None):
    """Four Q-values per cell (the paper's Fig. 4): triangles coloured by value, the numbers, and
    an arrow for the greedy action.

    Args:
        Q: a QTable or an array ``(S, 4)``.
        world: its GridWorld or CrawlerSim (possible moves); default: the QTable's.
        ax: the axes to draw in (default: a new figure's).
        fmt: a function that turns a value into its text.
        fontsize: of the numbers (default: fits the cells).

    Returns:
        The axes (with a colour bar's mappable in ``ax.collections[0]``).
    """
    ax = _axes(ax)
    rows, cols = _grid_of(world, Q)
    values = _values(Q).reshape(rows * cols, N_ACTIONS)
    valid = _valid(world, Q, values).reshape(rows * cols, N_ACTIONS)
    shown = np.where(valid & np.isfinite(values), values, np.nan)
    limit = float(np.nanmax(np.abs(shown))) if np.isfinite(shown).any() else 1.0
    limit = limit or 1.0
    polygons, colours = [], []
    # Triangles from the cell's centre to its sides: UP, DOWN, LEFT, RIGHT.
    corners = {0: ((-0.5, -0.5), (0.5, -0.5)), 1: ((-0.5, 0.5), (0.5, 0.5)),
               2: ((-0.5, -0.5), (-0.5, 0.5)), 3: ((0.5, -0.5), (0.5, 0.5))}
    for s in range(rows * cols):
        r, c = divmod(s, cols)
        for a in range(N_ACTIONS):
            if valid[s, a]:
                (x1, y1), (x2, y2) = corners[a]
                polygons.append([(c, r), (c + x1, r + y1), (c + x2, r + y2)])
                colours.append(shown[s, a])
    collection = PolyCollection(polygons, array=np.array(colours), cmap=_CMAP, edgecolors="#e0e0e0",
                                linewidths=0.5, norm=mpl.colors.Normalize(-limit, limit))
    ax.add_collection(collection)
    size = fontsize or max(4.0, 30.0 / max(rows, cols))
    offsets = {0: (0, -0.34), 1: (0, 0.36), 2: (-0.33, 0.01), 3: (0.33, 0.01)}
    for s in range(rows * cols):
        r, c = divmod(s, cols)
        for a in np.flatnonzero(valid[s]):
            dx, dy = offsets[a]
            ax.text(c + dx, r + dy, fmt(values[s, a]), ha="center", va="center", fontsize=size)
    best = best_actions(values, valid)
    single = best & (best.sum(axis=1) == 1)[:, None]
    _arrows(ax, single, cols, 0.3, color="#0d47a1", width=0.012)
    _label_grid(ax, rows, cols)
    ax.set_title("Q-values and greedy actions")
    return ax


def value_map(V, world, *, Q=None, ax=None, fmt: str = "{:.1f}", colorbar: bool = True):
    """A heat map of the state values with their numbers and the greedy policy's arrows.

    Args:
        V: state values ``(S,)`` or ``(rows, cols)``.
        world: the GridWorld or CrawlerSim.
        Q: action values ``(S, 4)`` (QTable or array); arrows point to its best
            actions (all of them on ties). Without Q, no arrows.
        ax: the axes (default: a new figure's).
        fmt: format of the numbers (``None``: no numbers).
        colorbar: add a colour bar.
    """
    ax = _axes(ax)
    rows, cols = int(world.rows), int(world.cols)
    grid = np.asarray(V, dtype=float).reshape(rows, cols)
    image = ax.imshow(grid, cmap="viridis", origin="upper")
    if colorbar:
        ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="V(s)")
    if fmt:
        light = grid < np.nanmin(grid) + 0.6 * (np.nanmax(grid) - np.nanmin(grid) or 1)
        for r in range(rows):
            for c in range(cols):
                ax.text(c, r + 0.32, fmt.format(grid[r, c]), ha="center", va="center",
                        fontsize=max(5.0, 36.0 / max(rows, cols)),
                        color="white" if light[r, c] else "black")
    if Q is not None:
        valid = np.asarray(world.valid, dtype=bool).reshape(rows * cols, N_ACTIONS)
        best = best_actions(_values(Q).reshape(rows * cols, N_ACTIONS), valid)
        terminal = np.asarray(getattr(world, "terminal", np.zeros((rows, cols), bool))).reshape(-1)
        _arrows(ax, best & ~terminal[:, None], cols, 0.36, color="white", edgecolor="black",
                linewidth=0.4, width=0.012)
    _label_grid(ax, rows, cols)
    ax.set_title("state values and the greedy policy")
    return ax


def running_mean(values: Sequence[float], window: int) -> np.ndarray:
    """The mean of the last ``window`` values at every step (fewer at the start);
    the same as the dashboard's curve (:func:`crawlerlib.draw.running_average`)."""
    return running_average(values, window)


def reward_per_step(rewards, *, ax=None, window: int = 20, best: float | None = None,
                    label: str = "reward"):
    """One run's reward at every step, with its running average (the paper's Fig. 5 curve).

    Args:
        rewards: the rewards (e.g. ``experiment.history.rewards``).
        ax: the axes (default: a new figure's).
        window: steps in the running average.
        best: draw the best gait's reward per step as a dashed line.
        label: legend label of the raw rewards.
    """
    ax = _axes(ax, (7.0, 3.0))
    r = np.asarray(rewards, dtype=float)
    steps = np.arange(1, len(r) + 1)
    ax.plot(steps, r, color="#b0bec5", lw=0.8, label=label)
    ax.plot(steps, running_mean(r, window), color="#1565c0", lw=2, label=f"average of {window}")
    if best is not None:
        ax.axhline(best, color="#2e7d32", ls="--", lw=1.2, label=f"best gait ({best:.2f})")
    ax.set_xlabel("step")
    ax.set_ylabel("reward")
    ax.legend(loc="lower right", fontsize="small")
    return ax


def cumulative_reward(rewards, *, ax=None, label: str | None = None, best: float | None = None):
    """The total reward after every step (its slope is the reward per step).

    Args:
        rewards: one run's rewards, or several runs as ``(runs, steps)`` (one line each).
        ax: the axes (default: a new figure's).
        label: legend label.
        best: draw the slope of the best gait from the origin, dashed.
    """
    ax = _axes(ax, (6.0, 3.5))
    r = np.atleast_2d(np.asarray(rewards, dtype=float))
    steps = np.arange(1, r.shape[1] + 1)
    for i, run in enumerate(r):
        ax.plot(steps, np.cumsum(run), lw=1.5, label=label if i == 0 else None)
    if best is not None:
        ax.plot(steps, best * steps, color="#2e7d32", ls="--", lw=1.2, label=f"best gait ({best:.2f}/step)")
    ax.set_xlabel("step")
    ax.set_ylabel("cumulative reward")
    if label is not None or best is not None:
        ax.legend(loc="upper left", fontsize="small")
    return ax


def _groups(result, by: str | None):
    """``[(label, rewards (runs, steps))]``: all runs, or one group per value of a parameter."""
    rewards = np.asarray(result.rewards if hasattr(result, "rewards") else result, dtype=float)
    rewards = np.atleast_2d(rewards)
    if by is None:
        return [(None, rewards)]
    if not hasattr(result, "param"):
        raise ValueError("by= needs a batch_run result (it knows every run's parameters)")
    values = result.param(by)
    return [(f"{by} = {v:g}", rewards[np.isclose(values, v)]) for v in np.unique(values)]


def learning_curves(result, *, by: str | None = None, ax=None, window: int = 10,
                    spread: str = "quartiles", best: float | None = None, label: str | None = None):
    """Mean reward per step over many runs, with the spread over the seeds.

    Args:
        result: a :func:`~crawlerlib.learning.batch.batch_run` result, or rewards ``(runs, steps)``.
        by: a parameter name (``"epsilon"``, ``"alpha"``, ``"gamma"``, …): one curve per value.
        ax: the axes (default: a new figure's).
        window: steps in the running average of each run before averaging.
        spread: ``"quartiles"`` (the middle half of the runs), ``"std"`` (± one
            standard deviation) or ``"none"``.
        best: draw the best gait's reward per step, dashed.
        label: legend label when there is one curve.
    """
    if spread not in ("quartiles", "std", "none"):
        raise ValueError(f"spread must be 'quartiles', 'std' or 'none', got {spread!r}")
    ax = _axes(ax, (7.0, 3.5))
    for name, rewards in _groups(result, by):
        smooth = np.array([running_mean(run, window) for run in rewards])
        steps = np.arange(1, smooth.shape[1] + 1)
        mean = smooth.mean(axis=0)
        (line,) = ax.plot(steps, mean, lw=2, label=name or label)
        if spread == "quartiles" and len(smooth) > 1:
            low, high = np.percentile(smooth, [25, 75], axis=0)
            ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, lw=0)
        elif spread == "std" and len(smooth) > 1:
            std = smooth.std(axis=0)
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2, lw=0)
    if best is not None:
        ax.axhline(best, color="#2e7d32", ls="--", lw=1.2, label=f"best gait ({best:.2f})")
    ax.set_xlabel("step")
    ax.set_ylabel(f"reward per step (average of {window})")
    runs = len(np.atleast_2d(result.rewards if hasattr(result, "rewards") else result))
    ax.set_title(f"learning curves over {runs} runs")
    if by is not None or label is not None or best is not None:
        ax.legend(fontsize="small")
    return ax


def parameter_sweep(result, param: str, *, ax=None, last: int = 50, metric: str = "reward",
                    best: float | None = None, log: bool = False):
    """The final reward per step against one parameter (ε, α, γ, …), with the spread over seeds.

    Args:
        result: a :func:`~crawlerlib.learning.batch.batch_run` result whose runs differ in ``param``.
        param: the parameter on the x axis, e.g. ``"epsilon"``.
        ax: the axes (default: a new figure's).
        last: ``metric="reward"``: the mean reward of each run's last ``last`` steps.
        metric: ``"reward"`` (what the runs earned at the end, exploration included) or
            ``"gait"`` (the reward per step of each run's final greedy gait).
        best: draw the best gait's reward per step, dashed.
        log: a logarithmic x axis (e.g. for α).
    """
    if metric not in ("reward", "gait"):
        raise ValueError(f"metric must be 'reward' or 'gait', got {metric!r}")
    ax = _axes(ax, (5.0, 3.5))
    x = result.param(param)
    if metric == "reward":
        score = np.asarray(result.rewards, dtype=float)[:, -last:].mean(axis=1)
    else:
        score = np.array([g.reward_per_step for g in result.greedy_gaits()])
    values = np.unique(x)
    groups = [score[np.isclose(x, v)] for v in values]
    mean = np.array([g.mean() for g in groups])
    low = np.array([np.percentile(g, 25) for g in groups])
    high = np.array([np.percentile(g, 75) for g in groups])
    ax.scatter(x, score, color="#90a4ae", s=10, alpha=0.6, label="runs")
    ax.plot(values, mean, "o-", color="#1565c0", lw=2, label="mean")
    ax.fill_between(values, low, high, color="#1565c0", alpha=0.15, lw=0, label="middle half")
    if best is not None:
        ax.axhline(best, color="#2e7d32", ls="--", lw=1.2, label=f"best gait ({best:.2f})")
    if log:
        ax.set_xscale("log")
    names = {"epsilon": "ε", "alpha": "α", "gamma": "γ", "lam": "λ"}
    ax.set_xlabel(names.get(param, param))
    ax.set_ylabel("final reward per step" if metric == "reward" else "greedy gait's reward per step")
    ax.legend(fontsize="small")
    return ax


def pose_strip(poses, *, ax=None, spacing: float | None = None, every: int = 1):
    """The robot's poses side by side: a move (``env.last_poses``) or a gait, frame by frame.

    Args:
        poses: :class:`~crawlerlib.worlds.crawler_physics.Pose` objects in order.
        ax: the axes (default: a new figure's).
        spacing: draw pose ``i`` shifted ``i × spacing`` cm to the right (a film strip);
            ``None`` draws every pose where its body really is, later ones darker.
        every: draw only every ``every``-th pose (and always the last).
    """
    ax = _axes(ax, (8.0, 2.5))
    poses = list(poses)
    chosen = [p for i, p in enumerate(poses) if i % every == 0 or i == len(poses) - 1]
    for i, pose in enumerate(chosen):
        dx = 0.0 if spacing is None else i * spacing
        shade = 0.25 + 0.75 * (i + 1) / len(chosen) if spacing is None else 1.0
        body = np.array(body_outline(pose)) + [dx, 0]
        ax.fill(body[:, 0], body[:, 1], color="#90a4ae", alpha=shade, ec="#37474f", lw=0.8)
        arm = np.array([pose.shoulder, pose.elbow, pose.tip]) + [dx, 0]
        ax.plot(arm[:, 0], arm[:, 1], color="#d84315" if pose.contact else "#455a64", lw=2,
                alpha=shade, solid_capstyle="round")
        for wheel in (pose.rear_wheel, pose.front_wheel):
            ax.add_patch(mpl.patches.Circle((wheel[0] + dx, wheel[1]), pose.rear_wheel[1],
                                            color="#37474f", alpha=shade))
    ax.axhline(0, color="#6d4c41", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_yticks([])
    if chosen:
        ax.set_title(f"{len(chosen)} poses; the body moved {chosen[-1].body_x - chosen[0].body_x:.1f} cm")
    return ax
