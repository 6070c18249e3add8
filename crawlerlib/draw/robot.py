"""The crawling robot drawn from the physics' poses (:class:`~crawlerlib.worlds.crawler_physics.Pose`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from crawlerlib.draw.svg import (
    _text,
    document,
    escape,
)

if TYPE_CHECKING:
    from crawlerlib.worlds.crawler_physics import Pose


# --- the robot -------------------------------------------------------------------------------

def body_outline(pose: Pose) -> list[tuple[float, float]]:
    """The body's corners in world coordinates (the pose's own :meth:`Pose.outline`)."""
    return pose.outline()


def robot(poses, *, width: float = 380, height: float = 170, duration: float = 0.25,
          note: str = "", zoom: float = 1.0) -> str:
    """The crawler drawn from its pose: ground, wheels, body, arm and the distance travelled.

    Args:
        poses: a :class:`~crawlerlib.worlds.crawler_physics.Pose`, or the list of poses
            of one move (``CrawlerSim.last_poses``): the drawing shows the last one and,
            in a browser, animates from the first to the last in ``duration`` seconds.
        width, height: size in pixels.
        duration: seconds of the animation between the first and the last pose.
        note: a line of text under the distance (e.g. the surface or the last reward).
        zoom: show it that many times larger, text and all.
    """
    poses = list(poses) if isinstance(poses, (list, tuple)) else [poses]
    last = poses[-1]
    scale = width / 62.0  # pixels per cm
    ground = height - 26.0
    left_cm = last.body_x - 14.0

    def px(x: float, y: float) -> tuple[float, float]:
        return (x - left_cm) * scale, ground - y * scale

    def points(pts) -> str:
        return " ".join("{:.1f},{:.1f}".format(*px(x, y)) for x, y in pts)

    def shapes(pose) -> dict[str, str]:
        return {"body": points(body_outline(pose)),
                "arm": points([pose.shoulder, pose.elbow, pose.tip])}

    final = shapes(last)
    animated = len(poses) > 1 and duration > 0
    frames = [shapes(p) for p in poses] if animated else []
    radius = max(last.rear_wheel[1], 0.5) * scale

    def animate(attribute: str, values: list[str]) -> str:
        if not animated:
            return ""
        return (f'<animate attributeName="{attribute}" values="{";".join(values)}" '
                f'dur="{duration:.3f}s" fill="freeze"/>')

    parts = [f'<rect width="{width:.0f}" height="{height:.0f}" fill="#f5f9ff"/>',
             f'<rect y="{ground:.1f}" width="{width:.0f}" height="{height - ground:.1f}" fill="#e8e2d6"/>',
             f'<line x1="0" x2="{width:.0f}" y1="{ground:.1f}" y2="{ground:.1f}" stroke="#6d4c41" '
             f'stroke-width="2"/>']
    first_mark = math.floor(left_cm / 5.0) * 5  # ground marks every 5 cm move with the world
    for mark in range(int(first_mark), int(left_cm + width / scale) + 5, 5):
        x, _ = px(mark, 0)
        tall = mark % 10 == 0
        low = ground + (7 if tall else 4)
        parts.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{ground:.1f}" y2="{low:.1f}" stroke="#6d4c41"/>')
        if tall:
            parts.append(_text(x, ground + 18, str(mark), 9.5, "#6d4c41"))
    parts.append(f'<polygon class="body" points="{final["body"]}" fill="#90a4ae" stroke="#37474f" '
                 f'stroke-width="1.5">{animate("points", [f["body"] for f in frames])}</polygon>')
    for name in ("rear_wheel", "front_wheel"):
        cx, cy = px(*getattr(last, name))
        moves = [px(*getattr(p, name)) for p in poses] if animated else []
        parts.append(f'<circle class="wheel" cx="{cx:.1f}" cy="{cy:.1f}" r="{radius:.1f}" fill="#37474f">'
                     f'{animate("cx", [f"{x:.1f}" for x, _ in moves])}'
                     f'{animate("cy", [f"{y:.1f}" for _, y in moves])}</circle>')
    tip_color = "#d84315" if last.contact else "#455a64"
    parts.append(f'<polyline class="arm" points="{final["arm"]}" fill="none" stroke="{tip_color}" '
                 f'stroke-width="4" stroke-linejoin="round" stroke-linecap="round">'
                 f'{animate("points", [f["arm"] for f in frames])}</polyline>')
    tx, ty = px(*last.tip)
    tips = [px(*p.tip) for p in poses] if animated else []
    parts.append(f'<circle class="tip" cx="{tx:.1f}" cy="{ty:.1f}" r="3" fill="{tip_color}">'
                 f'{animate("cx", [f"{x:.1f}" for x, _ in tips])}'
                 f'{animate("cy", [f"{y:.1f}" for _, y in tips])}</circle>')
    parts.append(_text(8, 16, f"distance {last.body_x:.1f} cm", 12.5, "#212121", "start",
                       ' class="distance" font-weight="bold"'))
    if note:
        parts.append(_text(8, 31, escape(note), 11, "#424242", "start"))
    contact = "tip on the ground" if last.contact else "tip in the air"
    parts.append(_text(width - 8, 16, contact, 11, tip_color, "end"))
    return document(width, height, parts, "the crawling robot", zoom=zoom)
