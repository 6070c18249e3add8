"""Checkpoint: the Q-table is saved every N steps and when a run fails; resume_qtable picks it up."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.checkpoint import (
    Checkpoint,
    SaveRescued,
    model_path_for,
    resume_model_based,
    resume_qtable,
)


class FailingWorld(cl.GridWorld):
    """The recorded robot, except that step number ``fail_at`` raises (a pulled cable)."""

    def __init__(self, fail_at: int):
        base = cl.recorded_robot()
        super().__init__(5, 5, base.rewards, max_steps=None)
        self.fail_at, self.calls = fail_at, 0

    def _move(self, state, action):
        self.calls += 1
        if self.calls == self.fail_at:
            raise ConnectionError("the cable was pulled")
        return super()._move(state, action)


def _experiment(env, Q, steps=100, seed=0):
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.5, seed=seed))
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
    return cl.Experiment(agent, env, steps=steps, seed=seed)


def test_saves_every_n_steps(tmp_path):
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    path = tmp_path / "q.npz"
    experiment = _experiment(env, Q)
    checkpoint = Checkpoint(Q, path, every=10)
    experiment.add_step_observer(checkpoint)
    at_20 = []
    experiment.add_step_observer(lambda exp, record: record.step == 20 and at_20.append(Q.copy()))
    experiment.run(max_steps=25)
    assert checkpoint.saves == 2 and checkpoint.saved_at == 20 and checkpoint.unsaved_steps == 5
    assert np.array_equal(cl.QTable.load(path, env).values, at_20[0].values)
    assert [p.name for p in tmp_path.iterdir()] == ["q.npz"]  # atomic: no temporary files left


def test_nothing_learned_is_lost_when_a_step_fails(tmp_path):
    env = FailingWorld(fail_at=37)
    Q = cl.QTable(env)
    path = tmp_path / "q.npz"
    checkpoint = Checkpoint(Q, path, every=10)
    with pytest.raises(ConnectionError):
        checkpoint.run(_experiment(env, Q))
    assert checkpoint.steps == 36 and checkpoint.saved_at == 36
    assert np.array_equal(cl.QTable.load(path, env).values, Q.values)


def test_resume_continues_from_the_saved_table(tmp_path):
    path = tmp_path / "q.npz"
    env = cl.recorded_robot()
    fresh = resume_qtable(path, env, initial=2.0)  # nothing saved yet: a new table
    assert np.all(fresh.values == 2.0)
    Q = cl.QTable(env)
    Checkpoint(Q, path, every=50).run(_experiment(env, Q, steps=50))
    again = resume_qtable(path, env)
    assert np.array_equal(again.values, Q.values)
    with pytest.raises(cl.QTableFileError, match="5 × 5"):
        resume_qtable(path, cl.GridWorld(3, 3))


def test_a_clean_run_ends_saved_and_bad_arguments_are_named(tmp_path):
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    checkpoint = Checkpoint(Q, tmp_path / "q.npz", every=7)
    checkpoint.run(_experiment(env, Q, steps=30))
    assert checkpoint.saved_at == 30 and checkpoint.saves == 5  # at 7, 14, 21, 28 and the end
    with pytest.raises(ValueError, match="every must be at least 1"):
        Checkpoint(Q, tmp_path / "q.npz", every=0)
    with pytest.raises(ValueError, match="Q must be a QTable"):
        Checkpoint(np.zeros((25, 4)), tmp_path / "q.npz")
    with pytest.raises(ValueError, match="learner must be one that learns a model"):
        Checkpoint(Q, tmp_path / "q.npz", learner=cl.QLearning(Q, alpha=0.5, gamma=0.9))


def _model_based_experiment(env, Q, learner, steps, seed=0):
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.0, seed=seed))
    agent.add_observer(learner)
    return cl.Experiment(agent, env, steps=steps, seed=seed)


def test_a_model_based_run_saves_its_model_and_resumes_with_it(tmp_path):
    path = tmp_path / "robot_q.npz"
    assert model_path_for(path) == tmp_path / "robot_q.model.npz"
    env = FailingWorld(fail_at=61)
    Q = resume_qtable(path, env)
    learner = resume_model_based(model_path_for(path), Q, gamma=0.9, optimistic=200.0)  # none yet: new
    assert learner.visits.sum() == 0
    checkpoint = Checkpoint(Q, path, every=25, learner=learner)
    with pytest.raises(ConnectionError):
        checkpoint.run(_model_based_experiment(env, Q, learner, steps=200))
    assert checkpoint.saved_at == 60 and (tmp_path / "robot_q.model.npz").exists()
    Q2 = resume_qtable(path, env)
    again = resume_model_based(model_path_for(path), Q2, gamma=0.9, optimistic=200.0)
    assert np.array_equal(again.visits, learner.visits) and again.visits.sum() == 60
    assert np.array_equal(again.counts, learner.counts)
    assert np.allclose(Q2.values, Q.values, atol=1e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot_q.model.npz", "robot_q.npz"]


# --- a save that fails ---------------------------------------------------------------------


@pytest.fixture
def full_disk(monkeypatch, tmp_path):
    """Saving into tmp_path/"full" fails as on a full disk; the rescue folder is a fresh home."""
    import errno

    full, home = tmp_path / "full", tmp_path / "home"
    real_save = cl.QTable.save

    def save(self, path):
        if full in type(path)(path).parents:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real_save(self, path)

    monkeypatch.setattr(cl.QTable, "save", save)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("USERPROFILE", str(home))
    return full / "q.npz", home


def test_a_failing_save_keeps_the_table_in_a_rescue_file_and_the_run_goes_on(full_disk):
    path, home = full_disk
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    checkpoint = Checkpoint(Q, path, every=10)
    with pytest.warns(SaveRescued, match="No space left on device") as caught:
        checkpoint.run(_experiment(env, Q, steps=100))
    assert len(caught) == 1  # one warning, not one per checkpoint
    assert checkpoint.steps == 100 and checkpoint.unsaved_steps == 0  # the run went on
    rescued = checkpoint.rescued
    assert rescued is not None and home in rescued.parents and str(rescued) in str(caught[0].message)
    assert np.array_equal(cl.QTable.load(rescued, env).values, Q.values)  # the last state saved
    assert "No space left" in str(checkpoint.save_error) and not path.exists()


def test_without_rescue_a_failing_save_raises_once_not_twice(full_disk):
    path, _ = full_disk
    env = cl.recorded_robot()
    Q = cl.QTable(env)
    checkpoint = Checkpoint(Q, path, every=10, rescue=False)
    with pytest.raises(OSError, match="No space left") as caught:
        checkpoint.run(_experiment(env, Q, steps=100))
    assert caught.value.__context__ is None  # no second save error on top of the first
    assert checkpoint.steps == 10
