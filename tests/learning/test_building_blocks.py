"""Wrong building blocks and seeds are named where they enter, not deep in a loop."""

import numpy as np
import pytest

import crawlerlib as cl


@pytest.fixture
def world():
    return cl.recorded_robot()


@pytest.mark.parametrize("make, parameter", [
    (lambda w: cl.EpsilonGreedy(None), "action values"),
    (lambda w: cl.Greedy("abc"), "action values"),
    (lambda w: cl.Softmax(np.zeros((25, 4))), "action values"),
    (lambda w: cl.EpsilonGreedy(cl.QTable(w), seed="a"), "seed"),
    (lambda w: cl.RandomPolicy(seed=-1), "seed"),
    (lambda w: cl.QLearning(None), "Q-table"),
    (lambda w: cl.Sarsa(np.zeros((25, 4))), "Q-table"),
    (lambda w: cl.Experiment(cl.Agent(cl.RandomPolicy()), w, seed="x"), "seed"),
    (lambda w: cl.greedy_cycle(None, w), "Q must be"),
    (lambda w: cl.greedy_cycle(np.zeros((4, 4)), w), r"\(25, 4\)"),
    (lambda w: cl.batch_run(w, seeds=10**9, steps=1), "seeds"),
    (lambda w: cl.batch_run(cl.CrawlerSim(surface_change_at=10), steps=5), "surface_change_at"),
])
def test_the_message_names_what_is_wrong(world, make, parameter):
    with pytest.raises(ValueError, match=parameter):
        make(world)


def test_a_random_policy_and_a_human_trainer_need_no_values():
    assert cl.RandomPolicy(seed=0).select(0, np.array([1, 0, 0, 1])) in (0, 3)
    trainer = cl.HumanTrainer()
    trainer.push("DOWN")
    assert trainer.select(0) == cl.Action.DOWN


def test_a_human_trainer_waiting_is_not_confused_with_a_bug(world):
    """Only "nothing queued" lets an episode go on; any other LookupError is a real
    error: the next step starts afresh so agent and environment agree again."""

    class Broken(cl.QLearning):
        calls = 0

        def observe(self, t):
            Broken.calls += 1
            if Broken.calls == 3:
                raise KeyError("a bug")
            return super().observe(t)

    agent = cl.Agent(cl.EpsilonGreedy(cl.QTable(world), 0.5, seed=0))
    agent.add_observer(Broken(cl.QTable(world)))
    experiment = cl.Experiment(agent, world, steps=50, seed=0)
    with pytest.raises(KeyError):
        experiment.run()
    stale, moved_to = agent.state, world.state
    assert stale != moved_to  # the environment moved, the agent never heard of it
    record = experiment.step()
    assert record.transition.state == world.state_index(world.start)  # asked afresh


def test_files_keep_the_usual_permissions(tmp_path, world):
    import os
    import stat

    mask = os.umask(0o022)
    try:
        path = cl.QTable(world).save(tmp_path / "q.npz")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o644
