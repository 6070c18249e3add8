"""Pictures of the continuous problems as SVG strings and as text.

Introduced in lesson 07. Pure functions of the state: the dashboard shows the
SVG, ``env.render()`` in ``"ansi"`` mode prints the text, and nothing here
needs matplotlib (the matplotlib figures live in :mod:`crawlerlib.plots`).
"""

from __future__ import annotations

import math

import numpy as np

from crawlerlib import draw

# Colours of the drawings, one place to change them.
GROUND, CAR, FLAG, TRACK, CART, POLE, PUSH = ("#8d6e63", "#1565c0", "#c62828", "#616161",
                                              "#37474f", "#ef6c00", "#2e7d32")
#: Colours of the tilings in :func:`tile_coding_svg` (repeated when there are more tilings).
TILING_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")



def _car():
    """The mountain car's module, for its constants (it imports this one, so not at import time)."""
    from crawlerlib.continuous import mountain_car

    return mountain_car


def _pole():
    """The pole balancing module, for its limits (it imports this one, so not at import time)."""
    from crawlerlib.continuous import pole

    return pole


def _svg(width: int, height: int, body: list[str], title: str) -> str:
    return draw.document(width, height, body, title)


def _arrow(x: float, y: float, direction: int, length: float, colour: str) -> str:
    """A horizontal arrow starting at (x, y), pointing right (+1) or left (−1)."""
    tip = x + direction * length
    head = tip - direction * 8
    return (f'<line x1="{x:.1f}" y1="{y:.1f}" x2="{tip:.1f}" y2="{y:.1f}" stroke="{colour}" '
            f'stroke-width="3"/><polygon points="{tip:.1f},{y:.1f} {head:.1f},{y - 5:.1f} '
            f'{head:.1f},{y + 5:.1f}" fill="{colour}"/>')


# --- mountain car ----------------------------------------------------------------------------

def mountain_car_svg(position: float, velocity: float = 0.0, action: int | None = None, *,
                     width: int = 400, height: int = 250) -> str:
    """The hill ``sin(3x)``, the goal flag and the car at ``position``.

    ``action`` (0 left, 1 none, 2 right) draws the push as an arrow.
    """
    car = _car()
    margin = 20

    def to_px(x, y):
        px = margin + (x - car.MIN_POSITION) / (car.MAX_POSITION - car.MIN_POSITION) * (width - 2 * margin)
        py = height - margin - (y + 1.0) / 2.2 * (height - 2 * margin)
        return px, py

    xs = np.linspace(car.MIN_POSITION, car.MAX_POSITION, 80)
    hill = " ".join("{:.1f},{:.1f}".format(*to_px(x, math.sin(3 * x))) for x in xs)
    left, bottom = to_px(car.MIN_POSITION, -1.0)
    right, _ = to_px(car.MAX_POSITION, -1.0)
    body = [f'<polygon points="{left:.1f},{height} {hill} {right:.1f},{height}" '
            f'fill="{GROUND}" fill-opacity="0.35" stroke="{GROUND}" stroke-width="2"/>']
    fx, fy = to_px(car.GOAL_POSITION, math.sin(3 * car.GOAL_POSITION))
    body.append(f'<line x1="{fx:.1f}" y1="{fy:.1f}" x2="{fx:.1f}" y2="{fy - 30:.1f}" '
                f'stroke="{FLAG}" stroke-width="2"/><polygon points="{fx:.1f},{fy - 30:.1f} '
                f'{fx - 16:.1f},{fy - 25:.1f} {fx:.1f},{fy - 20:.1f}" fill="{FLAG}"/>')
    cx, cy = to_px(position, math.sin(3 * position))
    # The car tilts with the hill; the slope 3 cos(3x) is rescaled to pixels.
    span = car.MAX_POSITION - car.MIN_POSITION
    pixels_per_height = (height - 2 * margin) / 2.2 / ((width - 2 * margin) / span)
    slope = math.degrees(math.atan(-3 * math.cos(3 * position) * pixels_per_height))
    body.append(f'<g transform="translate({cx:.1f},{cy:.1f}) rotate({slope:.1f})">'
                f'<rect x="-14" y="-16" width="28" height="10" rx="3" fill="{CAR}"/>'
                f'<circle cx="-8" cy="-4" r="4" fill="#212121"/>'
                f'<circle cx="8" cy="-4" r="4" fill="#212121"/></g>')
    if action in (0, 2):
        body.append(_arrow(cx, cy - 30, action - 1, 26, PUSH))
    body.append(f'<text x="{margin}" y="{margin}" font-family="sans-serif" font-size="12">'
                f"x = {position:+.3f}   v = {velocity:+.4f}</text>")
    return _svg(width, height, body, f"Mountain car at x = {position:.3f}")


def mountain_car_text(position: float, velocity: float, width: int = 60) -> str:
    """One line: the valley from −1.2 to 0.5, the car ``o`` and the goal ``F``."""
    car = _car()
    line = ["_"] * width
    line[-1] = "F"
    at = round((position - car.MIN_POSITION) / (car.MAX_POSITION - car.MIN_POSITION) * (width - 1))
    line[min(max(at, 0), width - 1)] = "o"
    return f"|{''.join(line)}|  x={position:+.3f} v={velocity:+.4f}\n"


# --- pole balancing --------------------------------------------------------------------------

def pole_svg(x: float, theta: float, action: int | None = None, *, width: int = 400,
             height: int = 250) -> str:
    """The track (±2.4 m), the cart at ``x`` and the pole at angle ``theta`` from upright.

    ``action`` (0 left, 1 right) draws the push as an arrow. The pole turns red
    beyond ±12°.
    """
    pole = _pole()
    margin = 20
    scale = (width - 2 * margin) / (2 * pole.TRACK_LIMIT + 1.0)  # pixels per metre
    track_y = height - 40
    cx = width / 2 + x * scale
    pole_length = 1.0 * scale  # the full pole, twice the half-length
    tip_x = cx + pole_length * math.sin(theta)
    tip_y = track_y - 20 - pole_length * math.cos(theta)
    fallen = abs((theta + math.pi) % (2 * math.pi) - math.pi) > pole.ANGLE_LIMIT
    limit_l, limit_r = width / 2 - pole.TRACK_LIMIT * scale, width / 2 + pole.TRACK_LIMIT * scale
    body = [f'<line x1="{limit_l:.1f}" y1="{track_y}" x2="{limit_r:.1f}" y2="{track_y}" '
            f'stroke="{TRACK}" stroke-width="3"/>',
            f'<line x1="{limit_l:.1f}" y1="{track_y - 10}" x2="{limit_l:.1f}" '
            f'y2="{track_y + 10}" stroke="{FLAG}" stroke-width="3"/>',
            f'<line x1="{limit_r:.1f}" y1="{track_y - 10}" x2="{limit_r:.1f}" '
            f'y2="{track_y + 10}" stroke="{FLAG}" stroke-width="3"/>',
            f'<rect x="{cx - 25:.1f}" y="{track_y - 30}" width="50" height="24" rx="4" '
            f'fill="{CART}"/>',
            f'<line x1="{cx:.1f}" y1="{track_y - 20}" x2="{tip_x:.1f}" y2="{tip_y:.1f}" '
            f'stroke="{FLAG if fallen else POLE}" stroke-width="6" stroke-linecap="round"/>',
            f'<circle cx="{cx:.1f}" cy="{track_y - 20}" r="4" fill="#fafafa"/>']
    if action in (0, 1):
        direction = 1 if action == 1 else -1
        body.append(_arrow(cx + direction * 30, track_y - 18, direction, 26, PUSH))
    body.append(f'<text x="{margin}" y="{margin}" font-family="sans-serif" font-size="12">'
                f"x = {x:+.2f} m   θ = {math.degrees(theta):+.1f}°</text>")
    return _svg(width, height, body, f"Cart at {x:.2f} m, pole at {math.degrees(theta):.1f}°")


def pole_text(x: float, theta: float, width: int = 49) -> str:
    """Two lines: the pole's lean (``|`` upright, ``/`` or ``\\`` leaning) above the cart."""
    pole = _pole()
    at = round((x + pole.TRACK_LIMIT) / (2 * pole.TRACK_LIMIT) * (width - 1))
    at = min(max(at, 0), width - 1)
    angle = (theta + math.pi) % (2 * math.pi) - math.pi
    lean = "|" if abs(angle) <= math.radians(4) else ("/" if angle > 0 else "\\")
    if abs(angle) > math.pi / 2:
        lean = "v"  # hanging down
    top = [" "] * width
    top[at] = lean
    track = ["-"] * width
    track[at] = "#"
    return (f" {''.join(top)}\n[{''.join(track)}]  x={x:+.2f} m "
            f"theta={math.degrees(angle):+.1f} deg\n")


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
    return _svg(width, height, body, f"{len(list(chosen))} tilings of {coder!r}")
