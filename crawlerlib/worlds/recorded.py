"""The reward model recorded from the paper's hardware robot (lessons 01 and 02).

The table is what the Teachingbox grid-world editor showed after the real
robot had tried every move (the paper's Fig. 5), in encoder ticks. Its best
gait is A3 → B3 → B4 → A4 at 5.75 ticks per action.
"""

from __future__ import annotations

from importlib import resources

from crawlerlib._validate import check_int, check_number
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.gridworld_format import parts_from_json


def recorded_robot(slip: float = 0.0, max_steps: int | None = None, noise: float = 0.0,
                   seed: int | None = None) -> GridWorld:
    """The recorded robot as a 5 × 5 GridWorld (a fresh copy each call).

    Args:
        slip: make it stochastic (see :class:`GridWorld`); the recording is deterministic.
        max_steps: episode length limit, ≥ 1 (the crawler is a continuing task: ``None``).
        noise: standard deviation, in encoder ticks and ≥ 0, of Gaussian noise on every
            sampled reward (the world's ``reward_noise``), like a real robot's readings.
            The table and the model stay the recording's expected rewards.
        seed: seed the world's random generator (slips and noise) now, as
            ``reset(seed=seed)`` does; ``None`` leaves it unseeded.
    """
    noise = _named("noise", noise)  # checked first, under the name the caller used
    seed = None if seed is None else check_int("seed", seed, 0)
    text = resources.files("crawlerlib.data").joinpath("recorded_robot.json").read_text("utf-8")
    table = parts_from_json(text)
    world = GridWorld.from_arrays(table.rewards, table.walls, table.terminal, start=(0, 0),
                                  slip=slip, max_steps=max_steps, reward_noise=noise)
    if seed is not None:
        world.reset(seed=seed)
    return world


def _named(name: str, noise: float) -> float:
    """``noise`` checked under the name the caller used (GridWorld calls it reward_noise)."""
    value = check_number(name, noise, 0.0)
    if value == float("inf"):
        raise ValueError(f"{name} must be a finite number, at least 0, got {noise!r}")
    return value
