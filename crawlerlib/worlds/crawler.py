"""CrawlerSim: the simulated crawling robot, a model of the paper's hardware robot.

The physics lives in :mod:`crawlerlib.worlds.crawler_physics`; this module turns
it into a Gymnasium environment. The physics is deterministic, so the
noise-free reward of every (cell, action) is computed once per geometry,
surface and encoder setting and kept in a table; a step looks its reward up
and adds the sensor noise. See ``docs/crawler_model.md``.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import gymnasium as gym
import numpy as np

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.worlds.actions import N_ACTIONS
from crawlerlib.worlds.crawler_files import load_sim, save_sim
from crawlerlib.worlds.crawler_physics import (
    SURFACES,
    CrawlerGeometry,
    Pose,
    Surface,
    arm_points,
    contact_map,
    displacement_table,
    joint_angles,
    joint_path,
    poses_along,
    to_ticks,
)
from crawlerlib.worlds.grid_env import GridEnv
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.labels import cell_label

__all__ = ["CrawlerSim", "CrawlerGeometry", "Pose", "Surface"]


class CrawlerSim(GridEnv):
    """The crawling robot, simulated: a body on wheels that pulls itself along with a two-joint arm.

    Description:
        The body rolls freely on two axles; an encoder on the rear axle measures
        how far it moves. A two-link arm at the front has two servos: joint g_y
        lifts and lowers the upper arm (rows; row 0 = arm up, the last row = arm
        down), joint g_x swings the forearm (columns A, B, … from stretched
        forward to folded back). When the arm's tip reaches the ground the body
        tilts up about its rear wheels and the tip grips; moving a joint then
        drags the body along. Friction decides how much: the farther ahead the
        tip, the less of the body's weight it carries and the sooner it slides;
        it slides sooner when pulling the body back than when pushing it, and a
        claw at the tip grips or skids depending on where it points. So a move
        and its reverse do not cancel, as on the real robot. Between two
        positions both servos move linearly in joint angle, and the body's
        motion is integrated along that path. On grass the tip slips for part
        of each stroke and pokes into the ground, so the best gait changes when
        the surface does. The default geometry and ground are fitted to the
        paper's recorded robot (``cl.fit_crawler``; the values and the physics
        are in docs/crawler_model.md): the tip first touches on the way down
        from row 1 and the best gait is a planted wiggle, like the robot's.

    Action Space:
        ``Discrete(4)``: ``Action.UP=0, DOWN=1, LEFT=2, RIGHT=3``, one joint by
        one position. A move past a joint's limit is not possible: the robot
        stays, reward 0, ``info["invalid_action"] = True``.

    Observation Space:
        ``Discrete(rows * cols)``: the cell ``row * cols + col`` of the two joints.

    Reward:
        The body's displacement during the move in encoder ticks, forward
        positive, rounded to a whole tick (no remainder is carried over, so a
        move's reward depends only on the cell and the action), plus Gaussian
        sensor noise of standard deviation ``noise`` ticks. ``invert_encoder``
        negates it. Moves with the tip in the air earn 0.

    Episode End:
        Never terminated: crawling is a continuing task. Truncated after
        ``max_steps`` steps if that is given (usually the Experiment's step
        limit ends an episode). ``reset`` puts the arm in the start cell, the
        body at ``x = 0`` and the ground back to the surface it had before a
        scheduled change.

    Arguments:
        rows, cols: positions of joint g_y and g_x (5 × 5 like the paper's robot;
            UC Berkeley's crawler has 9 × 13).
        geometry: a :class:`CrawlerGeometry` (default: the one fitted to the recorded robot).
        noise: standard deviation of the reward noise in ticks (≥ 0).
        surface: ``"tar"``, ``"grass"`` or a :class:`Surface` (e.g. a fitted one).
        surface_change_at: after this many steps of an episode the ground turns
            to grass (``None``: never).
        invert_encoder: the robot's DIP switch: negate the rewards, so it learns
            to walk backward.
        start: the start cell, default ``"A0"`` (arm up, forearm stretched).
        max_steps: episode length limit (``None``: no limit).
        seed: seed of the noise generator (also ``reset(seed=…)``).
        record_poses: put the sub-step poses of every move into
            ``info["poses"]`` (slower; ``last_poses`` always has them).
        render_mode: ``None`` or ``"ansi"``.

    Example::

        env = cl.CrawlerSim(noise=1.0, seed=0)
        state, info = env.reset()
        state, reward, terminated, truncated, info = env.step(cl.Action.DOWN)
    """

    def __init__(
        self,
        rows: int = 5,
        cols: int = 5,
        *,
        geometry: CrawlerGeometry | None = None,
        noise: float = 0.0,
        surface: str | Surface = "tar",
        surface_change_at: int | None = None,
        invert_encoder: bool = False,
        start: object = "A0",
        max_steps: int | None = None,
        seed: int | None = None,
        record_poses: bool = False,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(check_int("rows", rows, 2, 100), check_int("cols", cols, 2, 100),
                         start=start, max_steps=max_steps, render_mode=render_mode)
        self._geometry = _check_geometry(geometry, self.rows, self.cols)
        self.noise = noise
        self._base_surface = _check_surface(surface)
        self._surface = self._base_surface
        if surface_change_at is not None:
            surface_change_at = check_int("surface_change_at", surface_change_at, 0)
        self.surface_change_at = surface_change_at
        self._invert = _check_flag("invert_encoder", invert_encoder)
        self.record_poses = _check_flag("record_poses", record_poses)
        if seed is not None:
            seed = check_int("seed", seed, 0)
        gym.Env.reset(self, seed=seed)
        self.body_x = 0.0
        self._last_move: tuple | None = None
        self._last_poses: list[Pose] | None = None
        self._refresh_tables()

    # --- settings that change the reward table ----------------------------------------------

    @property
    def geometry(self) -> CrawlerGeometry:
        """The robot's shape (a frozen :class:`CrawlerGeometry`; assign a new one to change it)."""
        return self._geometry

    @geometry.setter
    def geometry(self, value: CrawlerGeometry) -> None:
        self._geometry = _check_geometry(value, self.rows, self.cols)
        self._refresh_tables()

    @property
    def noise(self) -> float:
        """Standard deviation of the reward's sensor noise, in ticks."""
        return self._noise

    @noise.setter
    def noise(self, value: float) -> None:
        self._noise = check_number("noise", value, 0.0, 1000.0)

    @property
    def invert_encoder(self) -> bool:
        """The DIP switch: when True the rewards are negated (the robot learns to walk backward)."""
        return self._invert

    @invert_encoder.setter
    def invert_encoder(self, value: bool) -> None:
        self._invert = _check_flag("invert_encoder", value)
        self._refresh_tables()

    @property
    def surface(self) -> str:
        """The name of the ground the robot is on now: ``"tar"``, ``"grass"`` or a fitted one's."""
        return self._surface.name

    @property
    def ground(self) -> Surface:
        """The :class:`Surface` the robot is on now (its grip, back grip and sink)."""
        return self._surface

    def set_surface(self, surface: str | Surface) -> None:
        """Change the ground now and for later episodes (a scheduled change still happens)."""
        self._base_surface = _check_surface(surface)
        self._switch_surface(self._base_surface)

    def _switch_surface(self, surface: Surface) -> None:
        if surface != self._surface:
            self._surface = surface
            self._refresh_tables()

    def _refresh_tables(self) -> None:
        cm, ticks = _tables(self.geometry, self.rows, self.cols, self._surface, self._invert)
        self._cm = cm.reshape(self.n_states, N_ACTIONS)
        self._ticks = ticks.reshape(self.n_states, N_ACTIONS)

    # --- the model --------------------------------------------------------------------------

    @property
    def expected_rewards(self) -> np.ndarray:
        """Noise-free rewards ``(S, 4)`` in ticks on the current surface (read-only)."""
        return self._ticks

    @property
    def contact(self) -> np.ndarray:
        """``(rows, cols)`` bool: cells where the tip is on the ground (current surface)."""
        return contact_map(self.geometry, self.rows, self.cols, self._surface)

    def to_gridworld(self) -> GridWorld:
        """The expected (noise-free) reward table as a GridWorld, to plan on or to edit."""
        rewards = self._ticks.reshape(self.rows, self.cols, N_ACTIONS)
        return GridWorld(self.rows, self.cols, rewards.copy(), start=self.start,
                         max_steps=self.max_steps)

    def sample_batch(self, states: np.ndarray, actions: np.ndarray,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised ``step`` for many independent robots (used by ``batch_run``).

        Same rewards as :meth:`step`: the table of the current surface plus
        noise; an impossible action stays put with reward 0 and no noise.

        Args:
            states, actions: int arrays of the same shape.
            rng: the generator for the noise.

        Returns:
            ``(next_states, rewards, terminated)`` arrays of that shape
            (``terminated`` is all False).
        """
        moves = np.asarray(states) * N_ACTIONS + np.asarray(actions)  # flat: take() is quick
        rewards = self._ticks.take(moves)
        if self._noise:
            sent = self.valid.take(moves)
            rewards = rewards + sent * (self._noise * rng.standard_normal(moves.shape))
        return self.successor.take(moves), rewards, np.zeros(moves.shape, dtype=bool)

    # --- stepping ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Arm to the start cell, body to ``x = 0``, surface back to the one before any scheduled change."""
        self.body_x = 0.0
        self._last_move, self._last_poses = None, None
        self._switch_surface(self._base_surface)
        return super().reset(seed=seed, options=options)

    def step(self, action):
        """Move one joint; returns ``(obs, reward, terminated, truncated, info)``."""
        if self.surface_change_at is not None and self.steps == self.surface_change_at:
            self._switch_surface(SURFACES["grass"])
        self._last_move, self._last_poses = None, None
        obs, reward, terminated, truncated, info = super().step(action)
        if self.record_poses:
            info["poses"] = self.last_poses
        return obs, reward, terminated, truncated, info

    def _move(self, state: int, action: int) -> tuple[int, float, bool, dict]:
        reward = self._ticks[state, action]
        if self._noise:
            reward += self._noise * self.np_random.standard_normal()
        self._last_move = (state, action, self.body_x, self._surface)
        self.body_x += self._cm[state, action]
        extra = {"displacement_cm": float(self._cm[state, action]), "surface": self._surface.name}
        return int(self.successor[state, action]), float(reward), False, extra

    # --- poses, for drawing -----------------------------------------------------------------

    def pose(self, state: int | None = None, body_x: float | None = None) -> Pose:
        """The crawler's :class:`Pose` in ``state`` (default: now) with its rear axle at ``body_x``."""
        s = self.state if state is None else self.state_index(state)
        x = self.body_x if body_x is None else check_number("body_x", body_x)
        return poses_along(self.geometry, self._angles(s), x, self._surface)[0]

    @property
    def last_poses(self) -> list[Pose]:
        """Poses at every sub-step of the last move (one pose if nothing moved)."""
        if self._last_poses is None:
            if self._last_move is None:
                self._last_poses = [self.pose()]
            else:
                s, a, x, surface = self._last_move
                path = joint_path(self._angles(s), self._angles(self.successor[s, a]),
                                  self.geometry.substeps)
                self._last_poses = poses_along(self.geometry, path, x, surface)
        return self._last_poses

    def _angles(self, state: int) -> np.ndarray:
        """(shoulder, elbow) angles of a state, degrees."""
        row, col = self.cell(state)
        shoulder, elbow = joint_angles(self.geometry, self.rows, self.cols)
        return np.array([shoulder[row], elbow[col]])

    def render(self) -> str | None:
        """The grid with the current cell marked ``@``, and where the body is."""
        grid = super().render()
        if grid is None:
            return None
        return grid + f"body x = {self.body_x:.1f} cm on {self._surface.name}\n"

    def __repr__(self) -> str:
        return (f"CrawlerSim({self.rows}, {self.cols}, noise={self._noise:g}, "
                f"surface={self._surface.name!r}, invert_encoder={self._invert})")

    # --- files ------------------------------------------------------------------------------

    def save(self, path) -> Path:
        """Save this simulator (grid, geometry, ground, noise, start) as versioned JSON, atomically.

        A teacher's fitted robot can be shared this way; :meth:`load` reads it back.
        """
        return save_sim(self, path)

    @classmethod
    def load(cls, path, **kwargs) -> CrawlerSim:
        """Load a simulator saved by :meth:`save` (keyword arguments override saved settings,
        e.g. ``seed``). A damaged or foreign file raises :class:`CrawlerSimFileError`."""
        return load_sim(path, CrawlerSim, **kwargs)


def _check_geometry(geometry: CrawlerGeometry | None, rows: int, cols: int) -> CrawlerGeometry:
    """The geometry (default: the fitted one), with the tip ahead of the rear axle in
    every cell: the model needs that, since the body pivots about the rear axle."""
    if geometry is None:
        return CrawlerGeometry()
    if not isinstance(geometry, CrawlerGeometry):
        raise ValueError(f"geometry must be a CrawlerGeometry, got {geometry!r}")
    shoulder, elbow = joint_angles(geometry, rows, cols)
    tip_x = arm_points(geometry, shoulder[:, None], elbow[None, :])[1][..., 0]
    if np.any(tip_x <= 0):
        row, col = np.argwhere(tip_x <= 0)[0]
        raise ValueError(f"geometry puts the arm's tip behind the rear axle in cell "
                         f"{cell_label(row, col)}; use a larger shoulder x or other joint ranges")
    return geometry


def _check_surface(surface: object) -> Surface:
    """A :class:`Surface`, from itself or one of the names in ``SURFACES``."""
    if isinstance(surface, Surface):
        return surface
    return SURFACES[check_choice("surface", surface, tuple(SURFACES))]


def _check_flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


@lru_cache(maxsize=32)
def _tables(geometry: CrawlerGeometry, rows: int, cols: int, surface: Surface,
            invert: bool) -> tuple[np.ndarray, np.ndarray]:
    """Displacement (cm) and noise-free reward (ticks) of every (cell, action), read-only.

    Computed once per setting: the physics is deterministic.
    """
    cm = displacement_table(geometry, rows, cols, surface)
    ticks = to_ticks(cm, geometry) * (-1.0 if invert else 1.0) + 0.0  # + 0.0: no -0.0
    for table in (cm, ticks):
        table.setflags(write=False)
    return cm, ticks
