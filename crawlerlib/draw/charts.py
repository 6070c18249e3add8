"""Small charts: lines against the step, the reward curve with its running average, gait bars.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from crawlerlib.draw.svg import (
    GAIT_COLORS,
    _text,
    document,
    escape,
    number,
)
from crawlerlib.learning.helpers import running_mean

# --- charts ----------------------------------------------------------------------------------

def line_chart(lines: Sequence[tuple[Sequence[float], str, str]], *, width: float = 380,
               height: float = 130, title: str = "", log: bool = False, x0: int = 0,
               zero_line: bool = True, zoom: float = 1.0) -> str:
    """A small line chart: ``lines`` is a list of ``(values, colour, label)``.

    Args:
        lines: the series, drawn against their index (``x0`` is the first index shown).
        width, height: size in pixels.
        title: text above the chart (left); the labels go on the right.
        log: logarithmic y axis (non-positive values are left out).
        x0: index of the first value, for the x-axis labels.
        zero_line: draw y = 0 (linear axis only).
        zoom: show it that many times larger, text and all.
    """
    left, right, top, bottom = 44.0, 8.0, 20.0, 18.0
    plot_w, plot_h = width - left - right, height - top - bottom
    series = [(np.asarray(v, dtype=float), paint, label) for v, paint, label in lines]
    if log:
        series = [(np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan), p, lab)
                  for v, p, lab in series]
    finite = np.concatenate([v[np.isfinite(v)] for v, _, _ in series] or [np.zeros(0)])
    n = max((len(v) for v, _, _ in series), default=0)
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if not log and zero_line:
        low, high = min(low, 0.0), max(high, 0.0)
    if high - low < 1e-12:
        low, high = low - 1.0, high + 1.0

    def px(i):
        return left + (i / max(n - 1, 1)) * plot_w

    def py(v):
        return top + (high - v) / (high - low) * plot_h

    parts = [f'<rect x="{left:.1f}" y="{top:.1f}" width="{plot_w:.1f}" height="{plot_h:.1f}" '
             f'fill="#fafafa" stroke="#e0e0e0"/>']
    if not log and zero_line and low < 0 < high:
        parts.append(f'<line x1="{left:.1f}" x2="{left + plot_w:.1f}" y1="{py(0):.1f}" y2="{py(0):.1f}" '
                     f'stroke="#bdbdbd" stroke-dasharray="3,3"/>')
    for v, paint, label in series:
        points = " ".join(f"{px(i):.1f},{py(y):.1f}" for i, y in enumerate(v) if math.isfinite(y))
        if points:
            parts.append(f'<polyline class="series" data-label="{escape(label)}" points="{points}" '
                         f'fill="none" stroke="{paint}" stroke-width="1.6"/>')
    tick = (lambda v: f"{10 ** v:.2g}") if log else number  # a log axis never reaches 0
    parts.append(_text(left - 4, top + 8, tick(high), 10, "#616161", "end"))
    parts.append(_text(left - 4, top + plot_h, tick(low), 10, "#616161", "end"))
    parts.append(_text(left, height - 4, str(x0 + 1 if n else 0), 10, "#616161", "start"))
    parts.append(_text(left + plot_w, height - 4, str(x0 + n), 10, "#616161", "end"))
    parts.append(_text(left, 13, escape(title), 11.5, "#212121", "start"))
    legend = "  ".join(f'<tspan fill="{paint}">■ {escape(label)}</tspan>'
                       for _, paint, label in series if label)
    parts.append(_text(left + plot_w / 2, height - 4, legend, 10.5, "#212121"))
    return document(width, height, parts, title or "chart", zoom=zoom)


def running_average(values: Sequence[float], window: int) -> np.ndarray:
    """The mean of the last ``window`` values at every step (fewer at the start): the learning
    loop's :func:`~crawlerlib.learning.helpers.running_mean`, for one curve."""
    return running_mean(values, window)


def reward_plot(rewards: Sequence[float], *, window: int = 20, last: int = 300,
                width: float = 380, height: float = 130, steps: int | None = None,
                zoom: float = 1.0) -> str:
    """Reward per step with its running average (the paper's Fig. 5 curve), last ``last`` steps.

    Args:
        rewards: the recent rewards, oldest first (a learner may keep only the latest ones).
        window: steps in the running average.
        last: how many of the latest steps to draw.
        width, height: size in pixels.
        steps: the real step number of the last reward (default ``len(rewards)``): the title
            and the x axis show real step numbers even when ``rewards`` holds only the latest.
        zoom: show it that many times larger, text and all.
    """
    rewards = np.asarray(rewards, dtype=float)
    steps = len(rewards) if steps is None else int(steps)
    if steps < len(rewards):
        raise ValueError(f"steps must be at least the number of rewards ({len(rewards)}), got {steps}")
    average = running_average(rewards, window)
    start = max(0, len(rewards) - last)
    mean = f"{average[-1]:.2f}" if len(average) else "–"
    return line_chart([(rewards[start:], "#b0bec5", "reward"),
                       (average[start:], "#1565c0", f"average of {window}")],
                      width=width, height=height, x0=steps - (len(rewards) - start), zoom=zoom,
                      title=(f"reward per step · step {steps} · average {mean}" if width >= 330
                             else f"reward · step {steps} · average {mean}"))  # a narrow plot


def gait_bars(learned, best, *, width: float = 380, name: str = "learned", best_name: str = "best",
              zoom: float = 1.0) -> str:
    """The learned gait's reward per step as a bar against the best gait's.

    Args:
        learned, best: :class:`~crawlerlib.learning.evaluation.Gait` (or ``None``).
        width: size in pixels.
        name: what to call the first gait (``"learned"``, ``"greedy"``).
        best_name: what to call the second.
        zoom: show it that many times larger, text and all.
    """
    rows = [(label, gait, paint) for label, gait, paint in
            ((name, learned, GAIT_COLORS[0]), (best_name, best, GAIT_COLORS[1])) if gait is not None]
    scale = max([abs(g.reward_per_step) for _, g, _ in rows] + [1e-9])
    bar_left, bar_w = 70.0, width - 130.0
    parts = []
    for k, (label, gait, paint) in enumerate(rows):
        y = 8 + 34 * k
        share = max(0.0, gait.reward_per_step) / scale
        path = " → ".join(gait.cells + gait.cells[:1]) if gait.cells else "(no cycle)"
        parts.append(_text(bar_left - 6, y + 12, label, 12, "#212121", "end"))
        parts.append(f'<rect x="{bar_left:.1f}" y="{y:.1f}" width="{bar_w:.1f}" height="16" fill="#eeeeee"/>'
                     f'<rect class="bar" data-gait="{label}" x="{bar_left:.1f}" y="{y:.1f}" '
                     f'width="{bar_w * share:.1f}" height="16" fill="{paint}"/>')
        parts.append(_text(bar_left + bar_w + 6, y + 12, f"{gait.reward_per_step:.2f}", 12, paint, "start",
                           ' font-weight="bold"'))
        parts.append(_text(bar_left, y + 28, escape(path), 10, "#616161", "start"))
    if learned is not None and best is not None and best.reward_per_step > 0:
        share = learned.reward_per_step / best.reward_per_step
        words = (f"{share:.0%} of the {best_name} gait" if share >= 0
                 else f"walks backwards ({learned.reward_per_step:.2f} per step)")
        parts.append(_text(bar_left, 8 + 34 * len(rows) + 8, escape(words), 11.5,
                           "#212121", "start", ' class="share"'))
    return document(width, 20 + 34 * len(rows), parts, "learned gait against the best gait", zoom=zoom)
