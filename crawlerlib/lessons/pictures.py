"""Pictures of the robot for lessons run without the dashboard (lesson 00).

A :class:`Picture` shows as SVG in a notebook and as one stable line of text
elsewhere, so nbval compares the text and skips the drawing. The drawing
itself is :func:`crawlerlib.draw.robot` (plain strings, no widgets).
"""

from __future__ import annotations

import re

from crawlerlib.worlds.actions import Action


class Picture:
    """An SVG drawing with a short text description (its ``repr``)."""

    def __init__(self, svg: str, text: str) -> None:
        self.svg = svg
        self.text = text

    def _repr_svg_(self) -> str:
        return self.svg

    def __repr__(self) -> str:
        return self.text


def robot_picture(env, note: str = "") -> Picture:
    """The simulated crawler as it is now (its last move animated in a browser)."""
    from crawlerlib import draw as svg

    drawing = svg.robot(env.last_poses, note=note)
    return Picture(drawing, f"<the robot in {env.label(env.state)}, {env.body_x:.1f} cm from the start>")


def filmstrip(env, actions, *, columns: int = 4, width: float = 240) -> Picture:
    """Make the moves ``actions`` in ``env`` (a CrawlerSim) and draw the robot after each one.

    The environment really moves (its state and ``body_x`` change). Each frame
    is labelled with the move, the cell reached and the reward.
    """
    from crawlerlib import draw as svg

    height = width * 170 / 380
    frames = [(svg.robot(env.last_poses, width=width, height=height,
                         note=f"start in {env.label(env.state)}"))]
    walked = [env.label(env.state)]
    for action in actions:
        a = Action[action.upper()] if isinstance(action, str) else Action(int(action))
        _, reward, *_ = env.step(a)
        walked.append(env.label(env.state))
        frames.append(svg.robot(env.last_poses, width=width, height=height,
                                note=f"{a.name} to {env.label(env.state)}: reward {reward:g}"))
    return Picture(tile(frames, columns=columns),
                   f"<{len(frames)} pictures of the robot: {' → '.join(walked)}, "
                   f"{env.body_x:.1f} cm from the start>")


def tile(drawings, *, columns: int = 4, gap: float = 6) -> str:
    """Lay SVG drawings out in a grid (left to right, then down) as one SVG string."""
    drawings = list(drawings)
    if not drawings:
        return '<svg xmlns="http://www.w3.org/2000/svg" width="0" height="0"/>'
    sizes = [_size(d) for d in drawings]
    width, height = max(w for w, _ in sizes), max(h for _, h in sizes)
    columns = max(1, min(columns, len(drawings)))
    rows = -(-len(drawings) // columns)
    placed = []
    for i, drawing in enumerate(drawings):
        x, y = (i % columns) * (width + gap), (i // columns) * (height + gap)
        placed.append(re.sub(r"^<svg ", f'<svg x="{x:.0f}" y="{y:.0f}" ', drawing.lstrip(), count=1))
    total_w, total_h = columns * (width + gap) - gap, rows * (height + gap) - gap
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0f}" height="{total_h:.0f}" '
            f'viewBox="0 0 {total_w:.0f} {total_h:.0f}">' + "".join(placed) + "</svg>")


def _size(drawing: str) -> tuple[float, float]:
    width = re.search(r'width="([\d.]+)', drawing)
    height = re.search(r'height="([\d.]+)', drawing)
    return (float(width.group(1)) if width else 400.0, float(height.group(1)) if height else 250.0)


def line_picture(values, *, label: str = "", title: str = "", width: float = 520,
                 height: float = 160, log: bool = False) -> Picture:
    """A small line chart of one series (e.g. steps per episode) as a :class:`Picture`."""
    from crawlerlib import draw as svg

    drawing = svg.line_chart([(list(values), "#1565c0", label)], width=width, height=height,
                             title=title, log=log)
    return Picture(drawing, f"<chart: {title or label}, {len(values)} points>")


def surface_plot(xs, ys, Z, *, labels=("x", "y", "z"), title: str = "", ax=None):
    """A 3-D surface of ``Z[j, i]`` over ``xs[i]``, ``ys[j]`` (e.g. the mountain car's cost to go,
    Sutton & Barto's Fig. 10.1). Returns the (3-D) axes."""
    import numpy as np

    if ax is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(6.0, 4.5))
        ax = fig.add_subplot(projection="3d")
    X, Y = np.meshgrid(xs, ys)
    ax.plot_surface(X, Y, Z, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_zlabel(labels[2])
    if title:
        ax.set_title(title)
    return ax


def table_picture(world, gaits=None, text: str = "") -> Picture:
    """A world's reward table drawn as the Teachingbox editor draws it (the paper's Fig. 5),
    with ``gaits`` (``{name: Gait}``) on top."""
    from crawlerlib import draw as svg

    return Picture(svg.reward_table(world, gaits=gaits or {}), text or "<a reward table>")
