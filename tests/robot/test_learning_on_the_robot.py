"""Learning on the robot: a fault mid-run loses nothing; after reconnecting, learning goes on."""

from __future__ import annotations

import numpy as np
import pytest
from robot_helpers import walks

import crawlerlib as cl
from crawlerlib.learning.checkpoint import Checkpoint, resume_qtable
from crawlerlib.robot import protocol
from crawlerlib.robot.errors import RobotDisconnected, RobotError, RobotTimeout


def _experiment(env, Q, steps):
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.3, seed=0))
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
    return cl.Experiment(agent, env, steps=steps, seed=0)


def _fault_at(virtual, step, kind, **options):
    def observer(experiment, record):
        if experiment.total_steps == step:
            virtual.inject(kind, command=protocol.WALK_AND_RETURN, **options)
    return observer


@pytest.mark.parametrize("kind, error", [("disconnect", RobotDisconnected),
                                         ("drop", RobotTimeout)])
def test_a_fault_mid_run_loses_nothing_and_learning_resumes(robot, virtual, tmp_path, kind,
                                                            error):
    path = tmp_path / "robot_q.npz"
    Q = resume_qtable(path, robot)
    experiment = _experiment(robot, Q, steps=60)
    experiment.add_step_observer(_fault_at(virtual, 23, kind))
    checkpoint = Checkpoint(Q, path, every=5)
    with pytest.raises(error):
        checkpoint.run(experiment)
    # Every completed step is in the file, and the failed step taught nothing.
    assert experiment.total_steps == checkpoint.steps == 23
    assert np.array_equal(cl.QTable.load(path, robot).values, Q.values)
    learned = [(t.state, t.action, t.reward) for t in experiment.history.transitions()]
    robots = [(e.before[0] * 5 + e.before[1], e.action, e.reward) for e in walks(virtual)]
    assert learned == robots[:23] and len(robots) == 24  # the 24th walk's reply never came

    # A new session: reconnect, pick up the saved table, go on where the robot stands.
    if kind == "disconnect":
        robot.reconnect()
    resumed = resume_qtable(path, robot)
    assert np.array_equal(resumed.values, Q.values)
    failed = walks(virtual)[23]
    where = virtual.firmware.cell
    assert where == failed.after != failed.before  # the failed walk did move the robot
    more = _experiment(robot, resumed, steps=30)
    Checkpoint(resumed, path, every=5).run(more)
    assert more.history.state[0] == robot.state_index(where)  # reset asked the robot
    assert more.total_steps == 30
    assert np.array_equal(cl.QTable.load(path, robot).values, resumed.values)


def test_set_env_switches_a_running_experiment_from_simulation_to_the_robot(robot, virtual):
    sim = cl.recorded_robot()
    Q = cl.QTable(sim)
    experiment = _experiment(sim, Q, steps=1000)
    experiment.run(max_steps=500)
    experiment.set_env(robot)
    experiment.run(max_steps=20)
    assert len(walks(virtual)) == 20 and experiment.total_steps == 520
    with pytest.raises(RobotError):
        virtual.inject("torn")
        experiment.run(max_steps=1)
    experiment.set_env(robot)  # resets: the robot reports where it is
    experiment.run(max_steps=5)
    assert experiment.total_steps == 525  # the failed step is not counted
