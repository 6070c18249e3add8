"""Agent and Experiment: running, stepping, observers, threads, history replay, switching worlds."""

import threading
import time

import numpy as np
import pytest

import crawlerlib as cl

TIMEOUT = 10.0  # seconds: a bug may fail a test, never hang the suite


def corridor(**kwargs):
    """1 × 4: moving right pays 1, 2, 3; everything else 0."""
    rewards = np.zeros((1, 4, 4))
    rewards[0, :3, cl.Action.RIGHT] = [1, 2, 3]
    return cl.GridWorld(1, 4, rewards, **{"max_steps": None, **kwargs})


def q_learning_setup(world, epsilon=0.3, seed=0, alpha=0.5, gamma=0.9, learner=cl.QLearning):
    Q = cl.QTable(world)
    policy = cl.EpsilonGreedy(Q, epsilon, seed=seed)
    agent = cl.Agent(policy)
    agent.add_observer(learner(Q, alpha=alpha, gamma=gamma))
    return Q, policy, agent


class Recorder:
    """An observer that keeps what it was told."""

    def __init__(self):
        self.transitions, self.episodes = [], 0

    def begin_episode(self):
        self.episodes += 1

    def observe(self, t):
        self.transitions.append(t)
        return None


# --- Agent --------------------------------------------------------------------------------


def test_agent_needs_an_episode_before_stepping():
    agent = cl.Agent(cl.RandomPolicy(seed=0))
    with pytest.raises(RuntimeError, match="begin_episode"):
        agent.step(corridor())


def test_observers_need_an_observe_method():
    with pytest.raises(ValueError, match="observe"):
        cl.Agent(cl.RandomPolicy()).add_observer(object())


def test_agent_tells_every_observer_and_returns_the_first_td_error():
    world = corridor()
    Q, _, agent = q_learning_setup(world)
    recorder = Recorder()
    agent.observers.insert(0, recorder)
    agent.begin_episode(*world.reset(seed=0))
    assert recorder.episodes == 1
    transition, td_error = agent.step(world)
    assert recorder.transitions == [transition]
    assert td_error == pytest.approx(transition.reward)  # Q was all zero
    assert list(transition.next_mask) == list(world.action_mask(transition.next_state))
    agent.remove_observer(recorder)
    agent.step(world)
    assert len(recorder.transitions) == 1


def test_on_policy_learners_get_the_action_that_is_taken_next():
    world = corridor()
    Q, _, agent = q_learning_setup(world, epsilon=0.5, learner=cl.Sarsa)
    agent.begin_episode(*world.reset(seed=0))
    previous = None
    for _ in range(50):
        transition, _ = agent.step(world)
        if previous is not None:
            assert transition.action == previous.next_action
            assert transition.state == previous.next_state
        assert transition.next_action is not None
        previous = transition


def test_off_policy_learners_do_not_make_the_agent_choose_ahead():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    agent.begin_episode(*world.reset())
    assert agent.step(world)[0].next_action is None


# --- Experiment: running and stepping -------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    ({"episodes": 0}, "episodes must be at least 1"),
    ({"steps": 0}, "steps must be at least 1"),
    ({"steps": 2.5}, "steps must be a whole number"),
])
def test_bad_experiment_parameters(kwargs, message):
    _, _, agent = q_learning_setup(corridor())
    with pytest.raises(ValueError, match=message):
        cl.Experiment(agent, corridor(), **kwargs)


def test_the_agent_must_be_an_agent():
    with pytest.raises(ValueError, match="agent must be a crawlerlib Agent"):
        cl.Experiment(cl.RandomPolicy(), corridor())


def test_run_does_episodes_times_steps_and_records_the_history():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    experiment = cl.Experiment(agent, world, episodes=3, steps=20, seed=1)
    history = experiment.run()
    assert len(history) == 60 and experiment.done and experiment.total_steps == 60
    assert history.episode == [e for e in range(3) for _ in range(20)]
    assert len(experiment.episode_rewards) == 3
    assert experiment.episode_rewards[1] == pytest.approx(history.rewards[20:40].sum())
    assert all(e == 0.3 for e in history.epsilon)
    assert experiment.run() is history and len(history) == 60  # done: nothing more


def test_episodes_end_at_terminal_cells_and_at_the_world_s_step_limit():
    world = corridor(terminals=["D0"], max_steps=7)
    Q, _, agent = q_learning_setup(world, epsilon=1.0)
    experiment = cl.Experiment(agent, world, episodes=30, steps=100, seed=2)
    history = experiment.run()
    lengths = np.bincount(history.episode)
    assert len(lengths) == 30 and lengths.max() <= 7
    ends = np.flatnonzero(np.diff(history.episode)) + 1
    for i in ends:  # every episode starts in the start cell again
        assert history.state[i] == 0
    assert any(history.terminated)
    for i in np.flatnonzero(history.terminated):
        assert history.next_state[i] == 3


def test_step_by_step_equals_run():
    def make():
        world = corridor()
        Q, _, agent = q_learning_setup(world, seed=5)
        return Q, cl.Experiment(agent, world, episodes=2, steps=15, seed=5)

    Q1, first = make()
    first.run()
    Q2, second = make()
    records = []
    while (record := second.step()) is not None:
        records.append(record)
    assert len(records) == 30 and records[-1].episode == 1 and records[-1].step == 15
    assert np.array_equal(Q1.values, Q2.values)
    assert first.history.action == second.history.action


def test_seeded_experiments_repeat_exactly_even_with_slip():
    def history(seed):
        world = corridor(slip=0.3)
        _, _, agent = q_learning_setup(world, seed=seed)
        return cl.Experiment(agent, world, steps=200, seed=seed).run()

    assert history(3).state == history(3).state
    assert history(3).state != history(4).state


def test_run_with_max_steps_continues_where_it_stopped():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    experiment = cl.Experiment(agent, world, episodes=2, steps=10)
    experiment.run(max_steps=4)
    assert experiment.total_steps == 4 and experiment.remaining_steps() == 16
    experiment.run(max_steps=100)
    assert experiment.total_steps == 20 and experiment.remaining_steps() == 0
    experiment.add_episodes(1)
    assert experiment.remaining_steps() == 10 and not experiment.done
    with pytest.raises(ValueError, match="count must be at least 1"):
        experiment.add_episodes(0)
    with pytest.raises(ValueError, match="max_steps must be at least 0"):
        experiment.run(max_steps=-1)


def test_step_and_episode_observers():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    experiment = cl.Experiment(agent, world, episodes=2, steps=5)
    steps, episodes = [], []
    experiment.add_step_observer(lambda exp, record: steps.append((exp, record.episode, record.step)))
    experiment.add_episode_observer(lambda exp, episode, total: episodes.append((episode, total)))
    experiment.run()
    assert [(e, s) for _, e, s in steps] == [(e, s) for e in range(2) for s in range(1, 6)]
    assert all(exp is experiment for exp, _, _ in steps)
    assert [e for e, _ in episodes] == [0, 1]
    assert [t for _, t in episodes] == pytest.approx(experiment.episode_rewards)


def test_progress_bar_runs_headless():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    assert len(cl.Experiment(agent, world, steps=30, progress=True).run()) == 30


# --- threads ------------------------------------------------------------------------------


def wait_for(condition, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.005)


def test_pause_resume_and_stop_from_another_thread():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    experiment = cl.Experiment(agent, world, steps=10_000_000)
    runner = threading.Thread(target=experiment.run, daemon=True)
    runner.start()
    try:
        wait_for(lambda: experiment.total_steps > 100)
        experiment.pause()
        assert experiment.paused
        time.sleep(0.05)
        held = experiment.total_steps
        time.sleep(0.1)
        assert experiment.total_steps == held  # nothing happens while paused
        experiment.resume()
        wait_for(lambda: experiment.total_steps > held + 100)
        experiment.stop()
        runner.join(TIMEOUT)
        assert not runner.is_alive()
        stopped_at = experiment.total_steps
        assert 0 < stopped_at < 10_000_000
        assert experiment.run(max_steps=5) is experiment.history  # run() again continues
        assert experiment.total_steps == stopped_at + 5
    finally:
        experiment.stop()
        runner.join(TIMEOUT)


def test_stop_while_paused_ends_the_run():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    experiment = cl.Experiment(agent, world, steps=10_000_000)
    experiment.pause()
    runner = threading.Thread(target=experiment.run, daemon=True)
    runner.start()
    time.sleep(0.05)
    assert experiment.total_steps == 0
    experiment.stop()
    runner.join(TIMEOUT)
    assert not runner.is_alive() and experiment.total_steps == 0


def test_changing_parameters_under_the_lock_from_another_thread():
    world = corridor()
    _, policy, agent = q_learning_setup(world, epsilon=1.0)
    experiment = cl.Experiment(agent, world, steps=10_000_000)
    runner = threading.Thread(target=experiment.run, daemon=True)
    runner.start()
    try:
        wait_for(lambda: experiment.total_steps > 50)
        with experiment.lock:
            policy.epsilon = 0.0
            changed_at = experiment.total_steps
        wait_for(lambda: experiment.total_steps > changed_at + 50)
    finally:
        experiment.stop()
        runner.join(TIMEOUT)
    assert not runner.is_alive()
    assert set(experiment.history.epsilon[changed_at:]) == {0.0}
    assert 1.0 in experiment.history.epsilon[:changed_at]


# --- history and switching worlds ---------------------------------------------------------


@pytest.mark.parametrize("learner", [cl.QLearning, cl.Sarsa, cl.QLambda, cl.SarsaLambda])
def test_replaying_the_history_into_a_fresh_learner_reproduces_the_table(learner):
    world = corridor(slip=0.2, terminals=["D0"], max_steps=12)
    Q, _, agent = q_learning_setup(world, epsilon=0.4, seed=8, learner=learner)
    experiment = cl.Experiment(agent, world, episodes=20, steps=10, seed=8)
    history = experiment.run()
    replayed = cl.QTable(world)
    assert history.replay_into(learner(replayed, alpha=0.5, gamma=0.9)) == len(history)
    assert np.allclose(replayed.values, Q.values)


def test_replay_feeds_several_learners_and_starts_their_episodes():
    world = corridor()
    _, _, agent = q_learning_setup(world)
    history = cl.Experiment(agent, world, episodes=3, steps=4).run()
    a, b = Recorder(), Recorder()
    history.replay_into(a, b)
    assert a.episodes == b.episodes == 3 and len(a.transitions) == 12


def test_set_env_keeps_what_was_learned_and_starts_a_new_episode():
    world = corridor()
    Q, _, agent = q_learning_setup(world, epsilon=0.5)
    experiment = cl.Experiment(agent, world, episodes=1, steps=200)
    experiment.run(max_steps=100)
    learned = Q.values.copy()
    other = corridor()
    other.set_reward("A0", "RIGHT", 100)
    experiment.set_env(other)
    record = experiment.step()
    assert experiment.env is other and record.transition.state == 0  # restarted in the new world
    assert np.count_nonzero(Q.values != learned) <= 1  # one update, nothing forgotten
    experiment.run()
    assert Q[0, cl.Action.RIGHT] > learned[0, cl.Action.RIGHT]


# --- parts of other worlds are refused when the run is built ----------------------------------


def test_a_table_of_another_size_is_refused_by_the_experiment_naming_both():
    small, large = cl.GridWorld(5, 5), cl.GridWorld(6, 6)
    _, _, agent = q_learning_setup(small)
    with pytest.raises(ValueError, match=r"policy EpsilonGreedy is for a 5 × 5 world, but the "
                                         r"environment GridWorld\(6, 6.*\) is 6 × 6"):
        cl.Experiment(agent, large)
    experiment = cl.Experiment(agent, small)
    with pytest.raises(ValueError, match="5 × 5 world, but the environment .* is 6 × 6"):
        experiment.set_env(large)
    assert experiment.env is small


def test_a_table_with_other_possible_moves_is_refused():
    world = cl.GridWorld(3, 3)
    _, _, agent = q_learning_setup(world)
    world.set_wall("B1", "RIGHT")  # after the table was made: it still offers B1 → C1
    with pytest.raises(ValueError, match=r"allows other moves than the environment .*"
                                         r"RIGHT from B1 is possible in the Q-table of the policy"):
        cl.Experiment(agent, world)


def test_a_learner_on_another_table_than_the_policy_s_is_refused_by_the_agent():
    agent = cl.Agent(cl.EpsilonGreedy(cl.QTable(cl.GridWorld(5, 5)), 0.1))
    with pytest.raises(ValueError, match=r"learner QLearning is for a 4 × 5 world, but the "
                                         r"Q-table of the policy EpsilonGreedy is 5 × 5"):
        agent.add_observer(cl.QLearning(cl.QTable(cl.GridWorld(4, 5))))
    assert agent.observers == []
    agent.add_observer(cl.QLearning(cl.QTable(cl.GridWorld(5, 5))))  # another table, same world


def test_a_mismatched_table_no_longer_fails_mid_run_with_an_index_error():
    _, _, agent = q_learning_setup(cl.GridWorld(5, 5))
    try:
        cl.Experiment(agent, cl.GridWorld(6, 6), steps=500, seed=0).run()
    except ValueError as error:
        assert "6 × 6" in str(error)
    else:
        pytest.fail("a 5 × 5 table ran on a 6 × 6 world")


# --- the written contracts ------------------------------------------------------------------


def test_crawlerlib_s_parts_fit_the_written_contracts():
    from crawlerlib.learning import contracts

    world = cl.GridWorld(2, 3)
    Q = cl.QTable(world)
    for policy in (cl.EpsilonGreedy(Q), cl.Greedy(Q), cl.Softmax(Q), cl.RandomPolicy(),
                   cl.HumanTrainer(Q)):
        assert isinstance(policy, contracts.Policy), policy
    for learner in (cl.QLearning(Q), cl.Sarsa(Q), cl.QLambda(Q), cl.SarsaLambda(Q)):
        assert isinstance(learner, contracts.EpisodeObserver), learner
    for env in (world, cl.recorded_robot(), cl.CrawlerSim()):
        assert isinstance(env, contracts.TabularWorld), env
    assert contracts.missing(object(), contracts.TabularWorld) == ["cols", "reset", "rows",
                                                                   "step", "valid"]


def test_a_policy_that_would_fail_on_its_first_step_is_refused_naming_what_it_lacks():
    class OnlySelect:
        def select(self, state, mask=None):
            return 0

    with pytest.raises(ValueError, match="has no after_step, parameters, plan_next"):
        cl.Agent(OnlySelect())


def test_the_history_logs_what_the_policy_reports():
    world = corridor()
    Q = cl.QTable(world)

    class Reporting(cl.Greedy):  # no epsilon attribute: it reports one
        def parameters(self):
            return {"epsilon": 0.42}

    history = cl.Experiment(cl.Agent(Reporting(Q)), world, steps=5).run()
    assert history.epsilon == [0.42] * 5
    history = cl.Experiment(cl.Agent(cl.Softmax(Q, 2.0)), world, steps=3).run()
    assert np.all(np.isnan(history.epsilon))
    assert cl.Softmax(Q, 2.0).parameters() == {"temperature": 2.0}
    assert cl.HumanTrainer(Q, fallback=cl.EpsilonGreedy(Q, 0.3)).parameters() == {"epsilon": 0.3}
