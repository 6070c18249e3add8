"""Pictures of the continuous problems as SVG strings and as text.

Introduced in lesson 07. Pure functions of the state: the dashboard shows the
SVG, ``env.render()`` in ``"ansi"`` mode prints the text, and nothing here
needs matplotlib (the matplotlib figures live in :mod:`crawlerlib.plots`).

Each problem's picture is written beside its physics, as Gymnasium does
(:mod:`~crawlerlib.continuous.mountain_car`, :mod:`~crawlerlib.continuous.pole`),
and is gathered here with the picture of tile coding. Imports run one way:
this module reads the problems, they never read it.
"""

from __future__ import annotations

import numpy as np

from crawlerlib import draw
from crawlerlib.continuous.mountain_car import mountain_car_svg, mountain_car_text
from crawlerlib.continuous.pole import pole_svg, pole_text

__all__ = ["mountain_car_svg", "mountain_car_text", "pole_svg", "pole_text", "tile_coding_svg"]

#: Colours of the tilings in :func:`tile_coding_svg` (repeated when there are more tilings).
TILING_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


# --- tile coding -----------------------------------------------------------------------------

def tile_coding_svg(coder, *, dims: tuple[int, int] = (0, 1), tilings=None, point=None,
                    names: tuple[str, str] | None = None, width: int = 320,
                    height: int = 320) -> str:
    """The tilings of a :class:`~crawlerlib.continuous.features.TileCoder` over two variables.

    Each tiling is a grid in its own colour. If ``point`` (a full state) is
    given, it is marked and the tile it switches on in each drawn tiling is
    filled: the few tiles whose weights make its value.

    Args:
        coder: the tile coder.
        dims: the two state variables drawn across and up.
        tilings: the tilings to draw (default: all).
        point: a state to mark, or ``None``.
        names: axis labels, e.g. ``("position", "velocity")``.
        width, height: the picture's size in pixels.
    """
    dx, dy = dims
    if dx == dy or not all(0 <= d < coder.dims for d in dims):
        raise ValueError(f"dims must be two different state variables between 0 and "
                         f"{coder.dims - 1}, got {dims!r}")
    chosen = range(coder.tilings) if tilings is None else list(tilings)
    margin = 34
    low, high = coder.low[[dx, dy]], coder.high[[dx, dy]]

    def to_px(u, v):
        px = margin + (u - low[0]) / (high[0] - low[0]) * (width - margin - 10)
        py = height - margin - (v - low[1]) / (high[1] - low[1]) * (height - margin - 10)
        return px, py

    body = []
    (x0, y0), (x1, y1) = to_px(low[0], low[1]), to_px(high[0], high[1])
    state = None if point is None else np.asarray(point, dtype=float)
    for t in chosen:
        colour = TILING_COLOURS[t % len(TILING_COLOURS)]
        if state is not None:
            lower, upper = coder.tile_box(state, t)
            (ax, ay), (bx, by) = to_px(lower[dx], lower[dy]), to_px(upper[dx], upper[dy])
            body.append(f'<rect x="{ax:.1f}" y="{by:.1f}" width="{bx - ax:.1f}" '
                        f'height="{ay - by:.1f}" fill="{colour}" fill-opacity="0.18"/>')
        lines = [f'M{to_px(u, low[1])[0]:.1f},{y0:.1f}V{y1:.1f}'
                 for u in coder.edges(t, dx)[1:-1]]
        lines += [f'M{x0:.1f},{to_px(low[0], v)[1]:.1f}H{x1:.1f}'
                  for v in coder.edges(t, dy)[1:-1]]
        body.append(f'<path d="{"".join(lines)}" stroke="{colour}" stroke-width="1" '
                    f'stroke-opacity="0.8" fill="none" class="tiling-{t}"/>')
    body.append(f'<rect x="{x0:.1f}" y="{y1:.1f}" width="{x1 - x0:.1f}" height="{y0 - y1:.1f}" '
                f'fill="none" stroke="#212121" stroke-width="1.5"/>')
    if state is not None:
        px, py = to_px(state[dx], state[dy])
        body.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="4" fill="#212121"/>')
    names = names or (f"state[{dx}]", f"state[{dy}]")
    font = 'font-family="sans-serif" font-size="11"'
    body.append(f'<text x="{(x0 + x1) / 2:.1f}" y="{height - 8}" text-anchor="middle" {font}>'
                f"{draw.escape(names[0])} ({low[0]:g} … {high[0]:g})</text>")
    body.append(f'<text x="12" y="{(y0 + y1) / 2:.1f}" text-anchor="middle" {font} '
                f'transform="rotate(-90 12 {(y0 + y1) / 2:.1f})">'
                f"{draw.escape(names[1])} ({low[1]:g} … {high[1]:g})</text>")
    return draw.document(width, height, body, f"{len(list(chosen))} tilings of {coder!r}")
