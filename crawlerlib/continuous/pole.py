"""Pole balancing (cart-pole): keep a pole upright on a cart by pushing the cart.

Introduced in lesson 07, with the equations of motion of Barto, Sutton &
Anderson (1983), "Neuronlike adaptive elements that can solve difficult
learning control problems", including their cart and pole friction, and their
Euler step of 0.02 s. :func:`cart_pole_accelerations` and :func:`cart_pole_step`
are the model as pure functions; :func:`pole_svg` and :func:`pole_text` draw a state.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from crawlerlib import draw
from crawlerlib._validate import check_choice, check_int
from crawlerlib.continuous.mountain_car import is_action as _is_action

GRAVITY = 9.8  # m/s²; with this sign an upright pole falls (as in Gymnasium's CartPole)
CART_MASS = 1.0  # kg
POLE_MASS = 0.1  # kg
HALF_LENGTH = 0.5  # m, from the pivot to the pole's centre of mass
FORCE = 10.0  # N, the push of either action
CART_FRICTION = 0.0005  # coefficient of friction of the cart on the track
POLE_FRICTION = 0.000002  # coefficient of friction of the pole on the cart
TAU = 0.02  # s, the Euler time step
TRACK_LIMIT = 2.4  # m, the cart must stay within ±2.4 m
ANGLE_LIMIT = math.radians(12.0)  # rad, balancing fails beyond ±12°
#: Start states are drawn uniformly within ±START_NOISE in each variable.
START_NOISE = 0.05
RENDER_MODES = ("ansi", "svg")
#: Colours of the picture: the track, its ends, the cart, the pole and a push.
TRACK, FLAG, CART, POLE, PUSH = "#616161", "#c62828", "#37474f", "#ef6c00", "#2e7d32"


def cart_pole_accelerations(state, force: float) -> tuple[float, float]:
    """``(ẍ, θ̈)`` of the cart and the pole for ``state = (x, ẋ, θ, θ̇)`` and a push ``force``.

    The equations of Barto, Sutton & Anderson (1983)::

        θ̈ = [g sin θ + cos θ (−F − m l θ̇² sin θ + μc sgn ẋ) / (mc + m) − μp θ̇ / (m l)]
             / [l (4/3 − m cos² θ / (mc + m))]
        ẍ = [F + m l (θ̇² sin θ − θ̈ cos θ) − μc sgn ẋ] / (mc + m)

    ``θ`` is the pole's angle from upright (positive leans towards +x).
    """
    _, x_dot, theta, theta_dot = state
    total = CART_MASS + POLE_MASS
    sin, cos = math.sin(theta), math.cos(theta)
    cart_friction = CART_FRICTION * math.copysign(1.0, x_dot) if x_dot != 0 else 0.0
    push = (-force - POLE_MASS * HALF_LENGTH * theta_dot ** 2 * sin + cart_friction) / total
    theta_acc = ((GRAVITY * sin + cos * push
                  - POLE_FRICTION * theta_dot / (POLE_MASS * HALF_LENGTH))
                 / (HALF_LENGTH * (4.0 / 3.0 - POLE_MASS * cos ** 2 / total)))
    x_acc = (force + POLE_MASS * HALF_LENGTH * (theta_dot ** 2 * sin - theta_acc * cos)
             - cart_friction) / total
    return x_acc, theta_acc


def cart_pole_step(state, force: float) -> tuple[float, float, float, float]:
    """One Euler step of ``TAU`` seconds: the new ``(x, ẋ, θ, θ̇)``.

    Positions move with the old velocities, velocities with the old
    accelerations, as in the 1983 paper.
    """
    x, x_dot, theta, theta_dot = state
    x_acc, theta_acc = cart_pole_accelerations(state, force)
    return (x + TAU * x_dot, x_dot + TAU * x_acc,
            theta + TAU * theta_dot, theta_dot + TAU * theta_acc)


def wrap_angle(theta: float) -> float:
    """The same angle in ``[-π, π)``."""
    return (theta + math.pi) % (2.0 * math.pi) - math.pi


class PoleBalance(gym.Env):
    """Balance a pole hinged on a cart (or swing it up) by pushing the cart left or right.

    Introduced in lesson 07.

    ## Description
    A pole stands on a cart that runs on a 4.8 m track. Every 0.02 s the
    agent pushes the cart with 10 N to the left or to the right. The
    dynamics are those of Barto, Sutton & Anderson (1983), friction
    included. In the balancing task the pole starts nearly upright and must
    not fall; in the swing-up variant (``swing_up=True``) it starts hanging
    down and must be swung up and held there.

    ## Action Space
    ``Discrete(2)``: 0 pushes the cart left (−10 N), 1 pushes it right (+10 N).

    ## Observation Space
    ``Box(4, float64)``: the cart position ``x`` (m), its velocity ``ẋ`` (m/s),
    the pole angle ``θ`` from upright (rad, positive leans right; in the
    swing-up variant kept within ``[-π, π)``) and its angular velocity
    ``θ̇`` (rad/s). The velocities are unbounded.

    ## Starting State
    Balancing: every variable uniform in ±0.05. Swing-up: the same, but with the
    pole hanging down (``θ`` near π). ``reset(options={"state": (x, ẋ, θ, θ̇)})``
    starts elsewhere.

    ## Reward
    Balancing (as in the 1983 paper): 0 on every step and −1 when the pole
    falls beyond ±12° or the cart leaves the track. Swing-up: ``(1 + cos θ)/2``
    on every step (1 upright, 0 hanging down) and −1 when the cart leaves the track.

    ## Episode End
    Terminated on a failure (balancing: ``|θ| > 12°`` or ``|x| > 2.4`` m;
    swing-up: ``|x| > 2.4`` m). Truncated after ``max_steps`` steps (500 = 10 s
    by default): a pole still up then counts as balanced.

    ## Arguments
    ``PoleBalance(swing_up=False, max_steps=500, render_mode=None)``:
    ``render_mode`` is ``None``, ``"ansi"`` (text) or ``"svg"`` (an SVG string).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}

    def __init__(self, swing_up: bool = False, max_steps: int | None = 500,
                 render_mode: str | None = None) -> None:
        if not isinstance(swing_up, (bool, np.bool_)):
            raise ValueError(f"swing_up must be True or False, got {swing_up!r}")
        self.swing_up = bool(swing_up)
        self.max_steps = None if max_steps is None else check_int("max_steps", max_steps, 1)
        if render_mode is not None:
            check_choice("render_mode", render_mode, RENDER_MODES)
        self.render_mode = render_mode
        big = float(np.finfo(np.float32).max)  # "unbounded", as in Gymnasium's CartPole
        high = np.array([2 * TRACK_LIMIT, big, math.pi, big])
        self.action_space = gym.spaces.Discrete(2)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self.state = (0.0, 0.0, math.pi if self.swing_up else 0.0, 0.0)
        self.steps = 0
        self.last_action: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode near upright (or hanging down); returns ``(obs, info)``."""
        super().reset(seed=seed)
        state = (options or {}).get("state")
        if state is None:
            state = self.np_random.uniform(-START_NOISE, START_NOISE, size=4)
            if self.swing_up:
                state[2] = wrap_angle(state[2] + math.pi)
        state = np.asarray(state, dtype=float)
        if state.shape != (4,) or not np.all(np.isfinite(state)):
            raise ValueError(f"options['state'] must be 4 finite numbers (x, x_dot, theta, "
                             f"theta_dot), got {state.tolist()}")
        self.state = tuple(float(v) for v in state)
        self.steps = 0
        self.last_action = None
        return self._observation(), {}

    def step(self, action):
        """Push for 0.02 s; returns ``(obs, reward, terminated, truncated, info)``."""
        if not _is_action(action, 2):
            raise ValueError(f"action must be 0 (push left) or 1 (push right), got {action!r}")
        action = int(action)
        x, x_dot, theta, theta_dot = cart_pole_step(self.state, FORCE if action else -FORCE)
        if self.swing_up:
            theta = wrap_angle(theta)
        self.state = (x, x_dot, theta, theta_dot)
        self.steps += 1
        self.last_action = action
        off_track = abs(x) > TRACK_LIMIT
        if self.swing_up:
            terminated = off_track
            reward = -1.0 if terminated else 0.5 * (1.0 + math.cos(theta))
        else:
            terminated = off_track or abs(theta) > ANGLE_LIMIT
            reward = -1.0 if terminated else 0.0
        truncated = (not terminated and self.max_steps is not None
                     and self.steps >= self.max_steps)
        return self._observation(), reward, terminated, truncated, {}

    def _observation(self) -> np.ndarray:
        return np.array(self.state)

    @property
    def upright(self) -> bool:
        """Whether the pole is within ±12° of upright."""
        return abs(wrap_angle(self.state[2])) <= ANGLE_LIMIT

    # --- pictures --------------------------------------------------------------------------

    def render(self) -> str | None:
        """The picture asked for by ``render_mode``: text (``"ansi"``) or SVG (``"svg"``)."""
        if self.render_mode == "svg":
            return self.to_svg()
        if self.render_mode == "ansi":
            return self.to_text()
        gym.logger.warn("PoleBalance(render_mode=...) was not set; use 'ansi' or 'svg', "
                        "or call env.to_svg() / env.to_text()")
        return None

    def to_svg(self, width: int = 400, height: int = 250) -> str:
        """The track, the cart and the pole as an SVG string (any render mode)."""
        return pole_svg(self.state[0], self.state[2], self.last_action, width=width, height=height)

    def to_text(self) -> str:
        """Two lines of text: the pole's lean and the cart on the track."""
        return pole_text(self.state[0], self.state[2])

    def __repr__(self) -> str:
        return f"PoleBalance(swing_up={self.swing_up}, max_steps={self.max_steps})"


# --- the picture --------------------------------------------------------------------------

def pole_svg(x: float, theta: float, action: int | None = None, *, width: int = 400,
             height: int = 250) -> str:
    """The track (±2.4 m), the cart at ``x`` and the pole at angle ``theta`` from upright.

    ``action`` (0 left, 1 right) draws the push as an arrow. The pole turns red
    beyond ±12°.
    """
    margin = 20
    scale = (width - 2 * margin) / (2 * TRACK_LIMIT + 1.0)  # pixels per metre
    track_y = height - 40
    cx = width / 2 + x * scale
    pole_length = 1.0 * scale  # the full pole, twice the half-length
    tip_x = cx + pole_length * math.sin(theta)
    tip_y = track_y - 20 - pole_length * math.cos(theta)
    fallen = abs((theta + math.pi) % (2 * math.pi) - math.pi) > ANGLE_LIMIT
    limit_l, limit_r = width / 2 - TRACK_LIMIT * scale, width / 2 + TRACK_LIMIT * scale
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
        body.append(draw.arrow(cx + direction * 30, track_y - 18, direction, 26, PUSH))
    body.append(f'<text x="{margin}" y="{margin}" font-family="sans-serif" font-size="12">'
                f"x = {x:+.2f} m   θ = {math.degrees(theta):+.1f}°</text>")
    return draw.document(width, height, body, f"Cart at {x:.2f} m, pole at {math.degrees(theta):.1f}°")


def pole_text(x: float, theta: float, width: int = 49) -> str:
    """Two lines: the pole's lean (``|`` upright, ``/`` or ``\\`` leaning) above the cart."""
    at = round((x + TRACK_LIMIT) / (2 * TRACK_LIMIT) * (width - 1))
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
