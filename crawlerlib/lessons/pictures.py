"""Pictures of the robot for lessons run without the dashboard (lesson 00).

A :class:`Picture` shows as SVG in a notebook and as one stable line of text
elsewhere, so nbval compares the text and skips the drawing. The drawing
itself is :func:`crawlerlib.ui.svg.robot` (plain strings, no widgets).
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
    from crawlerlib.ui import svg

    drawing = svg.robot(env.last_poses, note=note)
    return Picture(drawing, f"<the robot in {env.label(env.state)}, {env.body_x:.1f} cm from the start>")


def filmstrip(env, actions, *, columns: int = 4, width: float = 240) -> Picture:
    """Make the moves ``actions`` in ``env`` (a CrawlerSim) and draw the robot after each one.

    The environment really moves (its state and ``body_x`` change). Each frame
    is labelled with the move, the cell reached and the reward.
    """
    from crawlerlib.ui import svg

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
    columns = max(1, min(columns, len(frames)))
    rows = -(-len(frames) // columns)
    placed = []
    for i, frame in enumerate(frames):
        x, y = (i % columns) * (width + 6), (i // columns) * (height + 6)
        placed.append(re.sub(r"^<svg ", f'<svg x="{x:.0f}" y="{y:.0f}" ', frame, count=1))
    total_w, total_h = columns * (width + 6) - 6, rows * (height + 6) - 6
    drawing = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w:.0f}" height="{total_h:.0f}" '
               f'viewBox="0 0 {total_w:.0f} {total_h:.0f}">' + "".join(placed) + "</svg>")
    return Picture(drawing, f"<{len(frames)} pictures of the robot: {' → '.join(walked)}, "
                            f"{env.body_x:.1f} cm from the start>")
