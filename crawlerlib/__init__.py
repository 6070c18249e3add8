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
from crawlerlib.learning.batch import BatchResult, batch_run
from crawlerlib.learning.checkpoint import Checkpoint, SaveRescued, resume_model_based, resume_qtable
from crawlerlib.learning.evaluation import Gait, GaitTracker, best_gait, greedy_cycle, steps_to_hold
from crawlerlib.learning.experiment import Experiment, History
from crawlerlib.learning.learners import ExpectedSarsa, QLambda, QLearning, Sarsa, SarsaLambda
from crawlerlib.learning.model_based import ModelBasedLearner, ModelFileError
from crawlerlib.learning.planning import Sweep, value_iteration, value_iteration_sweeps
from crawlerlib.learning.policies import (
    EpsilonGreedy,
    Greedy,
    HumanTrainer,
    NothingQueued,
    Policy,
    RandomPolicy,
    Softmax,
)
from crawlerlib.learning.qtable import QTable, QTableFileError
from crawlerlib.learning.settings import LAB_SETTINGS
from crawlerlib.learning.vdbe import VDBE, VDBESoftmax
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.crawler import CrawlerSim
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.gridworld_files import GridWorldFileError, load_gridworld, save_gridworld
from crawlerlib.worlds.labels import cell_label, parse_cell
from crawlerlib.worlds.model import TabularModel
from crawlerlib.worlds.recorded import recorded_robot

__version__ = "0.1.0"

# Public names that live in modules with heavier or optional imports: loaded on first use.
_LAZY = {
    # fitting the simulator to a measured table (system identification)
    "fit_crawler": "crawlerlib.worlds.fitting",
    "FitResult": "crawlerlib.worlds.fitting",
    "CrawlerSimFileError": "crawlerlib.worlds.crawler_files",
    # the serial robot (imports pyserial when it connects)
    "CrawlerRobot": "crawlerlib.robot.environment",
    "VirtualRobot": "crawlerlib.robot.virtual",
    "RobotError": "crawlerlib.robot.errors",
    "RobotTimeout": "crawlerlib.robot.errors",
    "ProtocolError": "crawlerlib.robot.errors",
    "CommandRefused": "crawlerlib.robot.errors",
    "RobotDisconnected": "crawlerlib.robot.errors",
    "PortError": "crawlerlib.robot.errors",
    "list_ports": "crawlerlib.robot.ports",
    # lesson 07: continuous problems and function approximation
    "MountainCar": "crawlerlib.continuous",
    "PoleBalance": "crawlerlib.continuous",
    "TileCoder": "crawlerlib.continuous",
    "RBFFeatures": "crawlerlib.continuous",
    "LinearQ": "crawlerlib.continuous",
    "LinearSarsaLambda": "crawlerlib.continuous",
    "LinearQLearning": "crawlerlib.continuous",
}
_SUBPACKAGES = ("ui", "draw", "plots", "robot", "lessons", "continuous")


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        if name in _SUBPACKAGES:
            return importlib.import_module(f"crawlerlib.{name}")
        raise AttributeError(f"module 'crawlerlib' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | set(_SUBPACKAGES))
