"""The crawler's physics: geometry, kinematics, ground contact and the stroke integral.

Pure numpy functions of a frozen :class:`CrawlerGeometry`; the environment
:class:`~crawlerlib.worlds.crawler.CrawlerSim` builds its reward table from them.
See ``docs/crawler_model.md`` for the picture.

Coordinates: centimetres and degrees. The body frame has its origin at the rear
axle, x forward, y up; the world frame has the ground at ``y = 0`` and x forward.
Joint angles are measured counter-clockwise (up is positive): the shoulder angle
of the upper arm from the body's x axis, the elbow angle of the forearm from the
upper arm.

The model is quasi-static (no momentum). The body rests on its rear wheels and
either its front wheels or the arm's tip: if the tip would be below the ground
with the body level, the body pitches nose-up about the rear axle until the tip
is on the ground. A planted tip grips the ground, so moving the joints moves the
body; a tip in the air moves nothing. Coulomb friction decides whether the tip
holds: it carries less of the body's weight the farther ahead it is, so beyond
its holding reach it slides and the body stands. The reach is shorter for
backward pulls (the surface's ``back_grip``) and depends on the claw at the
tip, which digs in when dragged against its point and skids when dragged along
it. A holding tip moves the body by ``grip`` of its stroke. Between two
grid positions the servos move both joints linearly in joint angle, and the
displacement is integrated along that path in sub-steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crawlerlib._validate import check_int, check_number


@dataclass(frozen=True)
class CrawlerGeometry:
    """The crawler's shape and its joints' ranges (lengths in cm, angles in degrees).

    Attributes:
        wheel_radius: radius of the rear and front wheels; the rear axle is this
            high above the ground.
        wheelbase: distance from the rear axle to the front axle.
        shoulder: ``(x, y)`` of the shoulder joint in the body frame (from the rear axle).
        upper_arm: length from the shoulder to the elbow.
        forearm: length from the elbow to the tip.
        shoulder_range: shoulder angle at row 0 (arm up) and at the last row (arm down).
        elbow_range: elbow angle at column A and at the last column.
        tick_length: distance the body moves per encoder tick.
        claw: how much the tip's grip depends on the way its claw points, 0…1
            (0: a round tip that grips the same whichever way it points; 1: a
            claw pointing fully along the drag loses all of that grip).
        claw_angle: direction of the claw's point relative to the forearm
            (degrees, counter-clockwise from the forearm's direction elbow → tip).
        claw_width: how far (degrees) the claw must turn from straight down
            before it skids fully one way and digs in fully the other.
        hold_reach: how far ahead of the rear axle (cm) the planted tip still
            holds the body when it pushes it forward (Coulomb friction: the
            farther the tip, the less of the body's weight it carries);
            ``math.inf``: it always holds.
        substeps: number of sub-steps integrated per move.
    """

    # Fitted to the recorded robot by cl.fit_crawler (docs/crawler_model.md);
    # rounded to 3 decimals, which leaves its table unchanged.
    wheel_radius: float = 3.691
    wheelbase: float = 21.284
    shoulder: tuple[float, float] = (21.284, 2.692)
    upper_arm: float = 11.772
    forearm: float = 19.202
    shoulder_range: tuple[float, float] = (87.547, 9.722)
    elbow_range: tuple[float, float] = (-87.398, -114.79)
    tick_length: float = 0.116
    claw: float = 0.239
    claw_angle: float = -64.66
    claw_width: float = 40.241
    hold_reach: float = 80.597
    substeps: int = 20

    def __post_init__(self) -> None:
        for name in ("wheel_radius", "wheelbase", "upper_arm", "forearm", "tick_length"):
            check_number(name, getattr(self, name), 0, None, low_open=True)
        check_number("claw", self.claw, 0.0, 1.0)
        check_number("claw_angle", self.claw_angle, -180.0, 180.0)
        check_number("claw_width", self.claw_width, 0.0, 180.0, low_open=True)
        if self.hold_reach != math.inf:
            check_number("hold_reach", self.hold_reach, 0.0, None, low_open=True)
        check_int("substeps", self.substeps, 1, 10_000)
        for name, low, high in (("shoulder", None, None), ("shoulder_range", -180, 180),
                                ("elbow_range", -180, 180)):
            pair = getattr(self, name)
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise ValueError(f"{name} must be a pair of numbers (a, b), got {pair!r}")
            # Frozen and hashable (the reward table is cached per geometry): store a tuple.
            object.__setattr__(self, name, tuple(check_number(name, v, low, high) for v in pair))


@dataclass(frozen=True)
class Surface:
    """How the ground takes a planted tip.

    Attributes:
        name: ``"tar"`` or ``"grass"``.
        grip: the fraction of the tip's stroke that moves the body (1 = no slip;
            the rest of the stroke the tip slides over the ground).
        sink: how deep (cm) the tip pokes into the surface before it finds support.
        back_grip: the tip's friction while it would pull the body *backward*,
            relative to a forward push (1 = the same both ways; less: it slides
            sooner, like an angled foot on a slope of grass blades). It scales the
            geometry's ``hold_reach``, so with an unlimited reach it has no effect.
    """

    name: str
    grip: float = 1.0
    sink: float = 0.0
    back_grip: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a surface's name must be a non-empty string, got {self.name!r}")
        for name in ("grip", "back_grip"):
            check_number(name, getattr(self, name), 0.0, 1.0)
        check_number("sink", self.sink, 0.0, None)


#: Tar, fitted with the geometry to the recorded robot: a holding tip moves the body by
#: 77.7 % of its stroke, and its friction pulling the body back is 0.626 of pushing it.
TAR = Surface("tar", grip=0.777, back_grip=0.626)
#: Grass: the tip slides for 40 % of every stroke, pokes 0.5 cm in, and is less
#: direction-dependent (grass blades give both ways).
GRASS = Surface("grass", grip=0.6, sink=0.5, back_grip=0.8)
#: Idealised tar with the same friction both ways (with a geometry without a claw and with an
#: unlimited reach, every move is exactly reversible).
ISOTROPIC_TAR = Surface("isotropic tar")
SURFACES = {"tar": TAR, "grass": GRASS}


# --- kinematics ----------------------------------------------------------------------------


def joint_angles(geometry: CrawlerGeometry, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """The shoulder angle of every row and the elbow angle of every column (degrees)."""
    shoulder = np.linspace(*geometry.shoulder_range, rows) if rows > 1 else \
        np.array([geometry.shoulder_range[0]])
    elbow = np.linspace(*geometry.elbow_range, cols) if cols > 1 else \
        np.array([geometry.elbow_range[0]])
    return shoulder, elbow


def arm_points(geometry: CrawlerGeometry, shoulder_deg, elbow_deg) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions in the body frame, each of shape ``(..., 2)``."""
    a1 = np.radians(shoulder_deg)
    a2 = a1 + np.radians(elbow_deg)
    elbow = np.stack([geometry.shoulder[0] + geometry.upper_arm * np.cos(a1),
                      geometry.shoulder[1] + geometry.upper_arm * np.sin(a1)], axis=-1)
    tip = elbow + np.stack([geometry.forearm * np.cos(a2), geometry.forearm * np.sin(a2)], axis=-1)
    return elbow, tip


def rotate(points: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rotate body-frame points ``(..., 2)`` counter-clockwise by ``pitch`` (radians)."""
    c, s = np.cos(pitch), np.sin(pitch)
    x, y = points[..., 0], points[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def depth(geometry: CrawlerGeometry, tip: np.ndarray, surface: Surface = TAR) -> np.ndarray:
    """How high the tip is above its support with the body level (negative: it would be below)."""
    return geometry.wheel_radius + surface.sink + tip[..., 1]


def settle(geometry: CrawlerGeometry, tip: np.ndarray,
           surface: Surface = TAR) -> tuple[np.ndarray, np.ndarray]:
    """The body's pitch (radians, nose up positive) and whether the tip is on the ground.

    With the body level the tip is ``h = r + sink + tip_y`` above its support
    (``r`` the wheel radius). If ``h < 0`` the body pivots about the rear axle
    until the tip touches: ``r + sink + x sin(p) + y cos(p) = 0``, i.e.
    ``p = asin(-(r + sink) / |tip|) - atan2(y, x)``.
    """
    x, y = tip[..., 0], tip[..., 1]
    r = geometry.wheel_radius + surface.sink
    contact = depth(geometry, tip, surface) < 0
    reach = np.hypot(x, y)
    lift = np.arcsin(np.clip(-r / np.maximum(reach, r), -1.0, 1.0)) - np.arctan2(y, x)
    return np.where(contact, lift, 0.0), contact


def tip_offset(geometry: CrawlerGeometry, shoulder_deg, elbow_deg,
               surface: Surface = TAR) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For joint angles: the tip's horizontal distance ahead of the rear axle (world
    frame), the body pitch (radians), the contact flag and the tip's depth (see :func:`depth`)."""
    _, tip = arm_points(geometry, shoulder_deg, elbow_deg)
    pitch, contact = settle(geometry, tip, surface)
    return rotate(tip, pitch)[..., 0], pitch, contact, depth(geometry, tip, surface)


# --- the stroke ----------------------------------------------------------------------------


def joint_path(start: np.ndarray, end: np.ndarray, substeps: int) -> np.ndarray:
    """Joint angles at ``substeps + 1`` points, linear in joint space: shape ``(..., n+1, 2)``."""
    t = np.linspace(0.0, 1.0, substeps + 1)[:, None]
    start, end = np.asarray(start, float)[..., None, :], np.asarray(end, float)[..., None, :]
    return start + t * (end - start)


#: Over how many cm of reach the tip goes from holding to sliding (the rubber tip's give).
HOLD_SOFTNESS = 1.0


def claw_lean(geometry: CrawlerGeometry, shoulder_deg, elbow_deg, pitch) -> np.ndarray:
    """Where the claw points, from −1 (fully backward) to +1 (fully forward).

    The claw's direction in the world is the forearm's direction plus
    ``claw_angle``, turned by the body's pitch; its angle from straight down,
    divided by ``claw_width`` and clipped to ``[-1, 1]``, is the lean.
    """
    forearm = np.radians(np.asarray(shoulder_deg) + elbow_deg + geometry.claw_angle) + pitch
    from_down = np.angle(np.exp(1j * (forearm + np.pi / 2)))  # wrapped to (-pi, pi], 0 = down
    return np.clip(from_down / np.radians(geometry.claw_width), -1.0, 1.0)


def stroke_displacements(geometry: CrawlerGeometry, path: np.ndarray,
                         surface: Surface = TAR) -> np.ndarray:
    """How far the body moves forward in each sub-step of a joint path ``(..., n+1, 2)``.

    A planted tip moves the body by ``grip`` times its backward motion relative
    to the axle, if friction holds it (Coulomb): the tip carries the share
    ``W x_cm / x`` of the body's weight (``x`` its distance ahead of the rear
    axle), so it holds while ``x`` is within its holding reach, and slides with
    the body standing still beyond it. The reach is ``hold_reach`` times the
    friction of the drag direction relative to a forward push: ``1 - claw *
    lean⁺`` pushing the body forward, ``back_grip * (1 - claw * lean⁻)``
    pulling it back, where ``lean`` (:func:`claw_lean`) says how far the claw
    points forward (⁺) or backward (⁻): a claw skids when dragged along its
    point and digs in when dragged against it. The rubber tip's give spreads
    the change from holding to sliding over ``HOLD_SOFTNESS`` cm. A sub-step in
    which the tip touches down or lifts off counts only its planted part (the
    crossing is interpolated linearly). Returns shape ``(..., n)`` in cm.
    """
    offset, pitch, contact, height = tip_offset(geometry, path[..., 0], path[..., 1], surface)
    d0, d1 = height[..., :-1], height[..., 1:]
    h0, h1 = offset[..., :-1], offset[..., 1:]
    c0, c1 = contact[..., :-1], contact[..., 1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.clip(d0 / (d0 - d1), 0.0, 1.0)
    h_cross = h0 + cross * (h1 - h0)
    moved = np.where(c0 & c1, h0 - h1, 0.0)
    moved = np.where(~c0 & c1, h_cross - h1, moved)  # touch-down part-way
    moved = np.where(c0 & ~c1, h0 - h_cross, moved)  # lift-off part-way
    middle = 0.5 * (path[..., :-1, :] + path[..., 1:, :])
    lean = claw_lean(geometry, middle[..., 0], middle[..., 1],
                     0.5 * (pitch[..., :-1] + pitch[..., 1:]))
    forward = 1.0 - geometry.claw * np.maximum(lean, 0.0)
    backward = surface.back_grip * (1.0 - geometry.claw * np.maximum(-lean, 0.0))
    reach = geometry.hold_reach * np.where(moved < 0, backward, forward)
    holds = np.clip((reach - 0.5 * (h0 + h1)) / HOLD_SOFTNESS + 0.5, 0.0, 1.0)
    return surface.grip * moved * holds


def move_targets(rows: int, cols: int) -> np.ndarray:
    """``(rows, cols, 4, 2)`` target (row, col) of each action (clipped at the borders)."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    deltas = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])  # Action order: UP, DOWN, LEFT, RIGHT
    target = np.stack([r, c], axis=-1)[:, :, None, :] + deltas
    return np.clip(target, 0, [rows - 1, cols - 1])


def move_paths(geometry: CrawlerGeometry, rows: int, cols: int) -> np.ndarray:
    """Joint paths of every (cell, action): ``(rows, cols, 4, substeps + 1, 2)`` degrees.

    A move that is not possible has a path that stays put (and so moves nothing).
    """
    shoulder, elbow = joint_angles(geometry, rows, cols)
    target = move_targets(rows, cols)
    start = np.stack(np.meshgrid(shoulder, elbow, indexing="ij"), axis=-1)[:, :, None, :]
    end = np.stack([shoulder[target[..., 0]], elbow[target[..., 1]]], axis=-1)
    return joint_path(np.broadcast_to(start, end.shape), end, geometry.substeps)


def displacement_table(geometry: CrawlerGeometry, rows: int, cols: int,
                       surface: Surface = TAR) -> np.ndarray:
    """The body's forward displacement (cm) of every (cell, action): ``(rows, cols, 4)``."""
    path = move_paths(geometry, rows, cols)
    return stroke_displacements(geometry, path, surface).sum(axis=-1)


def contact_map(geometry: CrawlerGeometry, rows: int, cols: int,
                surface: Surface = TAR) -> np.ndarray:
    """``(rows, cols)`` bool: is the tip on the ground in that cell?"""
    shoulder, elbow = joint_angles(geometry, rows, cols)
    return tip_offset(geometry, shoulder[:, None], elbow[None, :], surface)[2]


def to_ticks(displacement_cm: np.ndarray, geometry: CrawlerGeometry) -> np.ndarray:
    """Encoder ticks of a displacement: rounded to the nearest whole tick."""
    return np.round(np.asarray(displacement_cm) / geometry.tick_length)


# --- poses, for drawing --------------------------------------------------------------------


Point = tuple[float, float]


@dataclass(frozen=True)
class Pose:
    """Where every part of the crawler is, in world coordinates (cm; ground at ``y = 0``).

    Attributes:
        body_x: the rear axle's distance from where the episode started (what the encoder measures).
        body_pitch: the body's nose-up tilt about the rear axle, degrees.
        shoulder_angle: the upper arm's angle from the body's x axis, degrees (up positive).
        elbow_angle: the forearm's angle from the upper arm, degrees.
        rear_wheel, front_wheel: the wheel axles (wheels of radius ``wheel_radius``).
        shoulder, elbow, tip: the arm's joints and its tip.
        contact: the tip is on the ground.
    """

    body_x: float
    body_pitch: float
    shoulder_angle: float
    elbow_angle: float
    rear_wheel: Point
    front_wheel: Point
    shoulder: Point
    elbow: Point
    tip: Point
    contact: bool

    def outline(self) -> list[Point]:
        """The body's corners in world coordinates: a box from behind the rear axle to the shoulder.

        Both drawings of the robot (the SVG in :mod:`crawlerlib.draw`, matplotlib in
        :func:`crawlerlib.plots.pose_strip`) draw the body from this.
        """
        (rx, ry), (sx, sy) = self.rear_wheel, self.shoulder
        pitch = math.radians(self.body_pitch)
        cos, sin = math.cos(pitch), math.sin(pitch)
        # The shoulder in the body frame (un-rotate it), then the box's corners in the body frame.
        bx, by = (sx - rx) * cos + (sy - ry) * sin, -(sx - rx) * sin + (sy - ry) * cos
        corners = ((-2.5, -0.6), (bx, -0.6), (bx, by + 1.2), (-2.5, by + 1.2))
        return [(rx + x * cos - y * sin, ry + x * sin + y * cos) for x, y in corners]


def poses_along(geometry: CrawlerGeometry, path: np.ndarray, body_x: float = 0.0,
                surface: Surface = TAR) -> list[Pose]:
    """The crawler's pose at each point of a joint path ``(n + 1, 2)`` that starts at ``body_x``."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    moved = stroke_displacements(geometry, path, surface) if len(path) > 1 else np.zeros(0)
    xs = body_x + np.concatenate([[0.0], np.cumsum(moved)])
    elbow, tip = arm_points(geometry, path[:, 0], path[:, 1])
    pitch, contact = settle(geometry, tip, surface)
    body_points = np.stack([np.zeros_like(tip), np.broadcast_to([geometry.wheelbase, 0.0], tip.shape),
                            np.broadcast_to(geometry.shoulder, tip.shape), elbow, tip], axis=1)
    world = rotate(body_points, pitch[:, None]) + np.stack([xs, np.full_like(xs, geometry.wheel_radius)],
                                                           axis=-1)[:, None, :]
    return [Pose(float(xs[i]), float(np.degrees(pitch[i])), float(path[i, 0]), float(path[i, 1]),
                 *(tuple(map(float, p)) for p in world[i]), bool(contact[i]))
            for i in range(len(path))]
