"""The mountain car: an underpowered car must rock back and forth to climb a hill.

Introduced in lesson 07, with the dynamics of Sutton & Barto, 2nd ed., §10.1
(the same as Gymnasium's ``MountainCar-v0``). :func:`mountain_car_step` is the
model as a pure function, so a test or a student can compute a step by hand;
:func:`mountain_car_svg` and :func:`mountain_car_text` draw a state.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from crawlerlib import draw
from crawlerlib._validate import check_choice, check_int, check_number

MIN_POSITION, MAX_POSITION = -1.2, 0.5
MAX_SPEED = 0.07
GOAL_POSITION = 0.5
#: Where an episode starts: a position drawn uniformly from this range, at rest.
START_RANGE = (-0.6, -0.4)
#: Action 0 pushes left, 1 does nothing, 2 pushes right.
ACTION_NAMES = ("push left", "no push", "push right")
RENDER_MODES = ("ansi", "svg")
#: Colours of the picture: the hill, the car, the goal flag and a push.
GROUND, CAR, FLAG, PUSH = "#8d6e63", "#1565c0", "#c62828", "#2e7d32"


def mountain_car_step(position: float, velocity: float, action: int) -> tuple[float, float]:
    """One step of the car: the new ``(position, velocity)``.

    ``v ← clip(v + 0.001 (action − 1) − 0.0025 cos(3 x), ±0.07)``, then
    ``x ← x + v``; at the left wall the car stops (``v = 0``), and the position
    never passes the goal at 0.5.
    """
    velocity += 0.001 * (action - 1) - 0.0025 * math.cos(3.0 * position)
    velocity = min(max(velocity, -MAX_SPEED), MAX_SPEED)
    position += velocity
    if position <= MIN_POSITION:
        position, velocity = MIN_POSITION, 0.0
    return min(position, MAX_POSITION), velocity


def is_action(action, n: int) -> bool:
    """Whether ``action`` is a whole number from 0 to ``n − 1`` (faster than ``Discrete.contains``)."""
    return (isinstance(action, (int, np.integer)) and not isinstance(action, bool)
            and 0 <= action < n)


def hill_height(position):
    """The height of the hill at ``position`` (a number or an array): ``sin(3 x)``."""
    return np.sin(3.0 * np.asarray(position, dtype=float))


class MountainCar(gym.Env):
    """Drive an underpowered car up a steep hill by first backing up the opposite slope.

    Introduced in lesson 07.

    ## Description
    A car sits in a valley between two hills. Its engine is too weak to drive
    straight up the right-hand hill to the goal; it has to rock back and forth
    to build up speed. The state is continuous, so a Q-table cannot hold it:
    this is the classic test of learning with tile coding (Sutton & Barto,
    2nd ed., §10.1, Fig. 10.1 and 10.2).

    ## Action Space
    ``Discrete(3)``: 0 pushes left (full throttle in reverse), 1 does nothing,
    2 pushes right.

    ## Observation Space
    ``Box([-1.2, -0.07], [0.5, 0.07], float64)``: the position ``x`` and the
    velocity ``v``. Each step ``v ← clip(v + 0.001 (a − 1) − 0.0025 cos(3x), ±0.07)``
    and ``x ← x + v`` (see :func:`mountain_car_step`). At the left wall the
    car stops.

    ## Starting State
    ``x`` uniform in ``[-0.6, -0.4)``, ``v = 0``; ``reset(options={"position": x,
    "velocity": v})`` starts elsewhere.

    ## Reward
    −1 on every step, so the return is minus the number of steps to the goal.

    ## Episode End
    Terminated when the car reaches the goal, ``x = 0.5``. Truncated after
    ``max_steps`` steps.

    ## Arguments
    ``MountainCar(max_steps=5000, render_mode=None)``: ``max_steps`` is the step
    limit (``None`` for none; a random agent can need many thousands of
    steps); ``render_mode`` is ``None``, ``"ansi"`` (text) or ``"svg"`` (an SVG
    string for the dashboard).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 30}

    def __init__(self, max_steps: int | None = 5000, render_mode: str | None = None) -> None:
        self.max_steps = None if max_steps is None else check_int("max_steps", max_steps, 1)
        if render_mode is not None:
            check_choice("render_mode", render_mode, RENDER_MODES)
        self.render_mode = render_mode
        self.low = np.array([MIN_POSITION, -MAX_SPEED])
        self.high = np.array([MAX_POSITION, MAX_SPEED])
        self.action_space = gym.spaces.Discrete(3)
        self.observation_space = gym.spaces.Box(self.low, self.high, dtype=np.float64)
        self.position, self.velocity = -0.5, 0.0
        self.steps = 0
        self.last_action: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at rest near the bottom of the valley; returns ``(obs, info)``."""
        super().reset(seed=seed)
        options = options or {}
        position = options.get("position")
        if position is None:
            position = self.np_random.uniform(*START_RANGE)
        self.position = check_number("position", position, MIN_POSITION, MAX_POSITION)
        self.velocity = check_number("velocity", options.get("velocity", 0.0),
                                     -MAX_SPEED, MAX_SPEED)
        self.steps = 0
        self.last_action = None
        return self._observation(), {}

    def step(self, action):
        """Push (or not) for one step; returns ``(obs, reward, terminated, truncated, info)``."""
        if not is_action(action, 3):
            raise ValueError(f"action must be 0 (push left), 1 (no push) or 2 (push right), "
                             f"got {action!r}")
        action = int(action)
        self.position, self.velocity = mountain_car_step(self.position, self.velocity, action)
        self.steps += 1
        self.last_action = action
        terminated = self.position >= GOAL_POSITION
        truncated = (not terminated and self.max_steps is not None
                     and self.steps >= self.max_steps)
        return self._observation(), -1.0, terminated, truncated, {}

    def _observation(self) -> np.ndarray:
        return np.array([self.position, self.velocity])

    # --- pictures --------------------------------------------------------------------------

    def render(self) -> str | None:
        """The picture asked for by ``render_mode``: text (``"ansi"``) or SVG (``"svg"``)."""
        if self.render_mode == "svg":
            return self.to_svg()
        if self.render_mode == "ansi":
            return self.to_text()
        gym.logger.warn("MountainCar(render_mode=...) was not set; use 'ansi' or 'svg', "
                        "or call env.to_svg() / env.to_text()")
        return None

    def to_svg(self, width: int = 400, height: int = 250) -> str:
        """The hill, the goal flag and the car as an SVG string (any render mode)."""
        return mountain_car_svg(self.position, self.velocity, self.last_action, width=width, height=height)

    def to_text(self) -> str:
        """One line of text: the valley with the car ``o`` and the goal ``F``."""
        return mountain_car_text(self.position, self.velocity)

    def __repr__(self) -> str:
        return f"MountainCar(max_steps={self.max_steps})"


# --- the picture ----------------------------------------------------------------------------

def mountain_car_svg(position: float, velocity: float = 0.0, action: int | None = None, *,
                     width: int = 400, height: int = 250) -> str:
    """The hill ``sin(3x)``, the goal flag and the car at ``position``.

    ``action`` (0 left, 1 none, 2 right) draws the push as an arrow.
    """
    margin = 20

    def to_px(x, y):
        px = margin + (x - MIN_POSITION) / (MAX_POSITION - MIN_POSITION) * (width - 2 * margin)
        py = height - margin - (y + 1.0) / 2.2 * (height - 2 * margin)
        return px, py

    xs = np.linspace(MIN_POSITION, MAX_POSITION, 80)
    hill = " ".join("{:.1f},{:.1f}".format(*to_px(x, math.sin(3 * x))) for x in xs)
    left, bottom = to_px(MIN_POSITION, -1.0)
    right, _ = to_px(MAX_POSITION, -1.0)
    body = [f'<polygon points="{left:.1f},{height} {hill} {right:.1f},{height}" '
            f'fill="{GROUND}" fill-opacity="0.35" stroke="{GROUND}" stroke-width="2"/>']
    fx, fy = to_px(GOAL_POSITION, math.sin(3 * GOAL_POSITION))
    body.append(f'<line x1="{fx:.1f}" y1="{fy:.1f}" x2="{fx:.1f}" y2="{fy - 30:.1f}" '
                f'stroke="{FLAG}" stroke-width="2"/><polygon points="{fx:.1f},{fy - 30:.1f} '
                f'{fx - 16:.1f},{fy - 25:.1f} {fx:.1f},{fy - 20:.1f}" fill="{FLAG}"/>')
    cx, cy = to_px(position, math.sin(3 * position))
    # The car tilts with the hill; the slope 3 cos(3x) is rescaled to pixels.
    span = MAX_POSITION - MIN_POSITION
    pixels_per_height = (height - 2 * margin) / 2.2 / ((width - 2 * margin) / span)
    slope = math.degrees(math.atan(-3 * math.cos(3 * position) * pixels_per_height))
    body.append(f'<g transform="translate({cx:.1f},{cy:.1f}) rotate({slope:.1f})">'
                f'<rect x="-14" y="-16" width="28" height="10" rx="3" fill="{CAR}"/>'
                f'<circle cx="-8" cy="-4" r="4" fill="#212121"/>'
                f'<circle cx="8" cy="-4" r="4" fill="#212121"/></g>')
    if action in (0, 2):
        body.append(draw.arrow(cx, cy - 30, action - 1, 26, PUSH))
    body.append(f'<text x="{margin}" y="{margin}" font-family="sans-serif" font-size="12">'
                f"x = {position:+.3f}   v = {velocity:+.4f}</text>")
    return draw.document(width, height, body, f"Mountain car at x = {position:.3f}")


def mountain_car_text(position: float, velocity: float, width: int = 60) -> str:
    """One line: the valley from −1.2 to 0.5, the car ``o`` and the goal ``F``."""
    line = ["_"] * width
    line[-1] = "F"
    at = round((position - MIN_POSITION) / (MAX_POSITION - MIN_POSITION) * (width - 1))
    line[min(max(at, 0), width - 1)] = "o"
    return f"|{''.join(line)}|  x={position:+.3f} v={velocity:+.4f}\n"
