"""The human trainer inside an experiment, and the bounded history."""

import numpy as np
import pytest

import crawlerlib as cl


def test_impossible_queued_moves_are_skipped_and_remembered():
    world = cl.recorded_robot()  # starts in A0: UP and LEFT are impossible there
    Q = cl.QTable(world)
    trainer = cl.HumanTrainer(Q)
    agent = cl.Agent(trainer)
    experiment = cl.Experiment(agent, world, steps=10, seed=0)
    for action in ("UP", "LEFT", "RIGHT"):
        trainer.push(action)
    record = experiment.step()
    assert record.transition.action == cl.Action.RIGHT
    assert trainer.skipped == [cl.Action.UP, cl.Action.LEFT]
    assert world.label(world.state) == "B0"


def test_sarsa_learns_with_a_greedy_stand_in_and_the_person_still_decides():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    Q[1, cl.Action.DOWN] = 5.0  # the greedy choice in B0
    trainer = cl.HumanTrainer(Q)
    agent = cl.Agent(trainer)
    agent.add_observer(cl.Sarsa(Q, alpha=0.5, gamma=0.9))
    experiment = cl.Experiment(agent, world, steps=10, seed=0)
    trainer.push("RIGHT")
    first = experiment.step()
    # The person had not chosen the next move: greedy DOWN stood in for SARSA's update ...
    assert first.transition.next_action == cl.Action.DOWN
    assert Q[0, cl.Action.RIGHT] == pytest.approx(0.5 * (0.0 + 0.9 * 5.0))
    # ... but the robot waits for the person, whose choice is what happens next.
    with pytest.raises(LookupError):
        experiment.step()
    assert world.label(world.state) == "B0" and agent.state == world.state
    trainer.push("RIGHT")
    assert experiment.step().transition.action == cl.Action.RIGHT


def test_forget_next_action_lets_a_new_policy_choose():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=1))
    agent.add_observer(cl.Sarsa(Q))
    experiment = cl.Experiment(agent, world, steps=10, seed=0)
    experiment.step()
    trainer = cl.HumanTrainer(Q)
    agent.policy = trainer
    agent.forget_next_action()
    trainer.push("DOWN")
    assert experiment.step().transition.action == cl.Action.DOWN


def test_history_limit_keeps_the_latest_steps_in_step():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.5, seed=2))
    experiment = cl.Experiment(agent, world, steps=1000, seed=0, history_limit=100)
    experiment.run()
    history = experiment.history
    assert 100 <= len(history) < 126
    columns = [history.episode, history.state, history.action, history.reward, history.next_state,
               history.terminated, history.truncated, history.td_error, history.epsilon,
               history.next_action]
    assert {len(column) for column in columns} == {len(history)}
    # the kept steps are the last ones: consecutive states chain up
    assert np.all(np.array(history.next_state[:-1]) == np.array(history.state[1:]))
    assert history.next_state[-1] == world.state


def test_history_limit_is_validated():
    world = cl.recorded_robot()
    agent = cl.Agent(cl.RandomPolicy(seed=0))
    with pytest.raises(ValueError, match="history_limit"):
        cl.Experiment(agent, world, history_limit=0)


def test_after_an_episode_the_next_one_starts_at_once():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    trainer = cl.HumanTrainer(Q)
    experiment = cl.Experiment(cl.Agent(trainer), world, episodes=2, steps=2, seed=0)
    for action in ("RIGHT", "DOWN"):
        trainer.push(action)
        experiment.step()
    # the episode ended in B1; the robot is back in the start cell for the next one,
    # so a person pressing UP sees it refused where the robot is drawn
    assert world.label(world.state) == "A0" and experiment.agent.state == world.state
    trainer.push("UP")
    trainer.push("DOWN")
    assert experiment.step().transition.action == cl.Action.DOWN
    assert trainer.skipped == [cl.Action.UP]
    trainer.push("RIGHT")
    experiment.step()
    assert experiment.done and world.label(world.state) != "A0"  # no reset after the last episode


@pytest.mark.parametrize("make, parameter", [
    (lambda: cl.Agent(None), "policy"),
    (lambda: cl.Experiment(cl.Agent(cl.RandomPolicy()), None), "env"),
    (lambda: cl.ExpectedSarsa(cl.QTable(cl.recorded_robot()), None), "policy"),
    (lambda: cl.HumanTrainer(fallback=5), "fallback"),
])
def test_wrong_building_blocks_are_named(make, parameter):
    with pytest.raises(ValueError, match=parameter):
        make()
