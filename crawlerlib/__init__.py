"""crawlerlib: learn reinforcement learning hands-on with a two-joint crawling robot.

One import line serves every lesson::

    import crawlerlib as cl

The core (worlds and learning) needs only numpy and gymnasium. The robot
driver (pyserial), the widgets (ipywidgets) and the plots (matplotlib) are
imported the first time you use them, so ``import crawlerlib`` works on a
headless machine without them.
"""

from __future__ import annotations

import importlib

from crawlerlib.learning.agent import Agent, Transition
from crawlerlib.learning.evaluation import Gait, GaitTracker, best_gait, greedy_cycle, steps_to_hold
from crawlerlib.learning.experiment import Experiment, History
from crawlerlib.learning.learners import ExpectedSarsa, QLambda, QLearning, Sarsa, SarsaLambda
from crawlerlib.learning.planning import Sweep, value_iteration, value_iteration_sweeps
from crawlerlib.learning.policies import (
    EpsilonGreedy,
    Greedy,
    HumanTrainer,
    Policy,
    RandomPolicy,
    Softmax,
)
from crawlerlib.learning.qtable import QTable, QTableFileError
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.gridworld_files import GridWorldFileError, load_gridworld, save_gridworld
from crawlerlib.worlds.labels import cell_label, parse_cell
from crawlerlib.worlds.model import TabularModel
from crawlerlib.worlds.recorded import recorded_robot

__version__ = "0.1.0"

# Public names that live in modules with heavier or optional imports: loaded on first use.
_LAZY = {
    # name: module
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        if name in ("ui", "plots", "robot"):
            return importlib.import_module(f"crawlerlib.{name}")
        raise AttributeError(f"module 'crawlerlib' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | {"ui", "plots", "robot"})
