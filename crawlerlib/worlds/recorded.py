"""The reward model recorded from the paper's hardware robot (lessons 01 and 02).

The table is what the Teachingbox grid-world editor showed after the real
robot had tried every move (the paper's Fig. 5), in encoder ticks. Its best
gait is A3 → B3 → B4 → A4 at 5.75 ticks per action.
"""

from __future__ import annotations

from importlib import resources

from crawlerlib._validate import check_int, check_number
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.gridworld_files import from_json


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
    text = resources.files("crawlerlib.data").joinpath("recorded_robot.json").read_text("utf-8")
    world = from_json(text)
    world.slip = check_number("slip", slip, 0.0, 1.0)
    world.max_steps = None if max_steps is None else check_int("max_steps", max_steps, 1)
    world.reward_noise = _named("noise", noise)
    world.start = (0, 0)
    if seed is not None:
        world.reset(seed=check_int("seed", seed, 0))
    return world


def _named(name: str, noise: float) -> float:
    """``noise`` checked under the name the caller used (GridWorld calls it reward_noise)."""
    value = check_number(name, noise, 0.0)
    if value == float("inf"):
        raise ValueError(f"{name} must be a finite number, at least 0, got {noise!r}")
    return value
