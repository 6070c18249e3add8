"""CrawlerRobot: the same Gymnasium API as the simulator, the robot's word as the truth."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from robot_helpers import TIMEOUT, walks

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot.environment import CrawlerRobot
from crawlerlib.robot.errors import RobotDisconnected, RobotError
from crawlerlib.robot.virtual import VirtualRobot


def test_same_spaces_masks_and_labels_as_the_simulated_worlds(robot):
    sim = cl.recorded_robot()
    assert robot.observation_space == gym.spaces.Discrete(25) == sim.observation_space
    assert robot.action_space == sim.action_space
    assert np.array_equal(robot.valid, sim.valid) and robot.labels == sim.labels
    state, info = robot.reset()
    assert robot.label(state) == "A3" and info["label"] == "A3"
    assert info["action_mask"].tolist() == [1, 1, 0, 1] and info["invalid_action"] is False
    state, reward, terminated, truncated, info = robot.step(Action.RIGHT)
    assert (robot.label(state), reward, terminated, truncated) == ("B3", 17.0, False, False)
    assert set(info) >= {"action_mask", "invalid_action", "label", "unexpected_state"}
    assert info["unexpected_state"] is False and info["raw_reward"] == 17


def test_gymnasium_passive_checker_passes(robot):
    """check_env's determinism test (reset with a seed, step, reset, step: same result) can
    not hold for a robot that cannot be teleported; Gymnasium's passive checks all do."""
    import warnings

    from gymnasium.wrappers import PassiveEnvChecker

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = PassiveEnvChecker(robot)
        env.reset(seed=0)
        for action in [Action.RIGHT, Action.DOWN, Action.LEFT, Action.UP, Action.LEFT]:
            env.step(action)


def test_impossible_moves_send_nothing(robot):
    robot.reset()
    sent = robot.stats.commands
    state, reward, _, _, info = robot.step(Action.LEFT)  # A3: the forearm is at its limit
    assert (robot.label(state), reward, info["invalid_action"]) == ("A3", 0.0, True)
    assert robot.stats.commands == sent


def test_reset_asks_the_robot_and_cannot_teleport(robot, virtual):
    virtual.world.state = virtual.world.state_index("D1")  # someone moved the arm by hand
    sent = robot.stats.commands
    state, info = robot.reset(seed=3)
    assert robot.label(state) == "D1" and robot.stats.commands == sent + 1
    with pytest.raises(ValueError, match="cannot be teleported"):
        robot.reset(options={"start": "A0"})


def test_the_robot_is_the_truth_when_it_is_not_where_expected(robot, virtual):
    robot.reset()
    virtual.world.state = virtual.world.state_index("C4")  # pushed by hand between steps
    state, reward, _, _, info = robot.step(Action.UP)
    assert robot.label(state) == "C3" and info["unexpected_state"] is True  # expected A2
    assert reward == walks(virtual)[-1].reward == -18  # C4 UP in the recorded table
    assert robot.stats.confirmations == 1
    assert robot.move_counts.sum() == 0  # not booked as A3-UP in the observed model


def test_encoder_inversion_and_reward_scale_on_the_host(virtual):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT, invert_encoder=True, reward_scale=0.5) as env:
        env.reset()
        _, reward, _, _, info = env.step(Action.RIGHT)
        assert reward == -8.5 and info["raw_reward"] == 17
    with pytest.raises(ValueError, match="reward_scale must be greater than 0"):
        CrawlerRobot(virtual.url, reward_scale=0)


def test_observed_gridworld_fills_in_like_the_teachingbox_editor(robot):
    robot.reset()
    for action in [Action.RIGHT, Action.DOWN, Action.LEFT, Action.UP] * 3:
        robot.step(action)
    world = robot.observed_gridworld()
    assert world.rewards[3, 0, Action.RIGHT] == 17 and world.rewards[4, 1, Action.LEFT] == -6
    assert robot.move_counts.sum() == 12 and np.count_nonzero(robot.move_counts) == 4
    assert cl.greedy_cycle(cl.QTable(robot), world, start=robot.state).cells


def test_after_an_error_a_step_needs_reset(robot, virtual):
    robot.reset()
    virtual.inject("drop")
    with pytest.raises(RobotError):
        robot.step(Action.DOWN)
    with pytest.raises(RobotError, match="call reset"):
        robot.step(Action.DOWN)
    robot.reset()
    assert robot.label(robot.step(Action.DOWN)[0]) == "A4"


def test_close_and_context_manager(virtual):
    with CrawlerRobot(virtual.url, timeout=TIMEOUT) as env:
        env.reset()
    assert env.link.closed
    with pytest.raises(RobotDisconnected, match="closed"):
        env.reset()
    env.close()  # twice is fine


def test_a_policy_learned_in_simulation_runs_on_the_robot_by_changing_one_line(robot):
    """The last lesson: learn on the model, then run greedily on the hardware, learning off."""
    sim = cl.recorded_robot()
    Q = cl.QTable(sim)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.3, seed=1))
    agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=0.9))
    cl.Experiment(agent, sim, steps=3000, seed=1).run()
    assert cl.greedy_cycle(Q, sim, start="A3").reward_per_step == pytest.approx(5.75)

    env = robot  # was: env = sim
    before = Q.values.copy()
    greedy = cl.Agent(cl.Greedy(Q, seed=0))
    history = cl.Experiment(greedy, env, steps=40).run()
    assert np.mean(history.rewards[-20:]) == pytest.approx(5.75)  # A3 → B3 → B4 → A4 → A3
    assert np.array_equal(Q.values, before)  # learning was switched off


def test_the_default_virtual_robot_behaves_like_the_hardware():
    """The recorded robot, σ 1.5 ticks of encoder noise, 0.1 s per move (issue 10)."""
    virtual = VirtualRobot(transport="crawler", seed=0)
    assert virtual.move_time == 0.1
    assert isinstance(virtual.world, cl.GridWorld) and virtual.world.reward_noise == 1.5
    assert np.array_equal(virtual.world.rewards, cl.recorded_robot().rewards)
    assert virtual.world.surface == "tar"
    virtual.world.set_surface("grass")  # the dashboard's Surface control
    assert not np.array_equal(virtual.world.rewards, cl.recorded_robot().rewards)
    virtual.world.set_surface("tar")
    assert np.array_equal(virtual.world.rewards, cl.recorded_robot().rewards)


def test_a_saved_simulator_is_served_with_sim(tmp_path):
    """--sim FILE: a teacher's own robot (noise 0 and move time 0: its exact table, fast)."""
    sim = cl.CrawlerSim(surface="grass")
    path = sim.save(tmp_path / "sim.json")
    with VirtualRobot(transport="crawler", sim=path, noise=0, move_time=0) as virtual:
        assert isinstance(virtual.world, cl.CrawlerSim)
        with CrawlerRobot(virtual.url, timeout=TIMEOUT) as env:
            state, _ = env.reset()
            assert env.label(state) == "A0"
            for action in [Action.DOWN, Action.DOWN, Action.DOWN, Action.RIGHT, Action.UP]:
                s = env.state
                _, reward, *_ = env.step(action)
                assert reward == round(sim.expected_rewards[s, action])
    with pytest.raises(ValueError, match="either a world or sim"):
        VirtualRobot(cl.recorded_robot(), sim=path)
