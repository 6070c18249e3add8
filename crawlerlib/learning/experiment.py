"""Experiments: run an agent in an environment for some episodes of some steps.

``Experiment(agent, env, episodes=1, steps=300).run()`` is the paper's lab run.
An experiment can also go one ``step()`` at a time (the dashboard's Step
button), be paused, resumed or stopped from another thread (the dashboard runs
it in a background thread while sliders change α, γ and ε), switch to another
environment without losing the Q-table (simulation → robot), and keeps a
history of every step that can be replayed into a learner.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from crawlerlib._validate import check_int
from crawlerlib.learning import contracts
from crawlerlib.learning.agent import Agent, Transition
from crawlerlib.learning.matching import check_agent_fits
from crawlerlib.learning.policies import NothingQueued

_NAN = float("nan")


@dataclass
class History:
    """What happened at every step, as parallel lists (one entry per step)."""

    episode: list = field(default_factory=list)
    state: list = field(default_factory=list)
    action: list = field(default_factory=list)
    reward: list = field(default_factory=list)
    next_state: list = field(default_factory=list)
    terminated: list = field(default_factory=list)
    truncated: list = field(default_factory=list)
    td_error: list = field(default_factory=list)
    epsilon: list = field(default_factory=list)
    next_action: list = field(default_factory=list)
    #: Keep only about the last ``limit`` steps (None: all), so a run of hours fits in memory.
    limit: int | None = None

    def __len__(self) -> int:
        return len(self.reward)

    def _columns(self) -> list[list]:
        return [self.episode, self.state, self.action, self.reward, self.next_state,
                self.terminated, self.truncated, self.td_error, self.epsilon, self.next_action]

    def append(self, episode: int, transition: Transition, td_error, epsilon) -> None:
        self.episode.append(episode)
        self.state.append(transition.state)
        self.action.append(transition.action)
        self.reward.append(transition.reward)
        self.next_state.append(transition.next_state)
        self.terminated.append(transition.terminated)
        self.truncated.append(transition.truncated)
        self.td_error.append(np.nan if td_error is None else td_error)
        self.epsilon.append(epsilon)
        self.next_action.append(transition.next_action)
        if self.limit is not None and len(self) >= self.limit + max(1, self.limit // 4):
            for column in self._columns():  # trim in chunks: deleting one by one is slow
                del column[:-self.limit]

    @property
    def rewards(self) -> np.ndarray:
        return np.asarray(self.reward, dtype=float)

    def transitions(self):
        """The steps as :class:`Transition` objects, with the next action filled in: the one
        an on-policy learner was told (also at the end of an episode that was cut short),
        else the action taken next in the same episode."""
        for i in range(len(self)):
            same_episode = i + 1 < len(self) and self.episode[i + 1] == self.episode[i]
            next_action = self.next_action[i]
            if next_action is None and same_episode:
                next_action = self.action[i + 1]
            yield Transition(self.state[i], self.action[i], self.reward[i], self.next_state[i],
                             self.terminated[i], self.truncated[i], next_action)

    def replay_into(self, *learners) -> int:
        """Let learners learn from these steps as if they had watched them (e.g. a
        human trainer's demonstration). Returns the number of steps replayed."""
        count, episode = 0, None
        for t, ep in zip(self.transitions(), self.episode, strict=True):
            for learner in learners:
                if ep != episode and contracts.hears_episodes(type(learner)):
                    learner.begin_episode()
                learner.observe(t)
            episode, count = ep, count + 1
        return count


@dataclass(slots=True)
class StepRecord:
    """What one ``Experiment.step()`` did, passed to step observers."""

    episode: int
    step: int
    transition: Transition
    td_error: float | None


class Experiment:
    """Run ``agent`` in ``env`` for ``episodes`` episodes of at most ``steps`` steps.

    Args:
        agent: the :class:`Agent` (its policy and learners).
        env: a Gymnasium environment (CrawlerSim, GridWorld, CrawlerRobot, ...). A grid
            world must have the size and the possible moves of the agent's Q-tables
            (checked here and by :meth:`set_env`).
        episodes: number of episodes (≥ 1).
        steps: step limit per episode (≥ 1); the crawler never ends an episode by itself.
        seed: seed for the environment's first reset (reproducible runs).
        progress: show a progress bar (tqdm) during :meth:`run`.
        history_limit: keep only about the last this many steps in :attr:`history`
            (``None``: all of them).
    """

    def __init__(self, agent: Agent, env, episodes: int = 1, steps: int = 300, *,
                 seed: int | None = None, progress: bool = False,
                 history_limit: int | None = None) -> None:
        if not isinstance(agent, Agent):
            raise ValueError(f"agent must be a crawlerlib Agent, got {agent!r}")
        self.agent = agent
        self.env = _checked_env(env, agent)
        self.episodes = check_int("episodes", episodes, 1)
        self.steps = check_int("steps", steps, 1)
        self.seed = None if seed is None else check_int("seed", seed, 0)
        self.progress = progress
        if history_limit is not None:
            history_limit = check_int("history_limit", history_limit, 1)
        self.history = History(limit=history_limit)
        self.lock = threading.RLock()
        self.episode = 0
        self.step_in_episode = 0
        self.total_steps = 0
        self.episode_rewards: list[float] = []
        self._episode_reward = 0.0
        self._need_reset = True
        self._seeded = False
        self._stop = threading.Event()
        self._running = threading.Event()
        self._running.set()
        self.step_observers: list = []
        self.episode_observers: list = []

    # --- observers ------------------------------------------------------------------------

    def add_step_observer(self, callback) -> None:
        """``callback(experiment, record)`` after every step (a :class:`StepRecord`)."""
        self.step_observers.append(callback)

    def add_episode_observer(self, callback) -> None:
        """``callback(experiment, episode, total_reward)`` after every episode."""
        self.episode_observers.append(callback)

    # --- state ----------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        """True when all episodes have been run."""
        return self.episode >= self.episodes

    @property
    def total_reward(self) -> float:
        """The sum of every reward so far (also of the steps the history no longer keeps)."""
        return float(sum(self.episode_rewards) + self._episode_reward)

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def pause(self) -> None:
        """Hold a running :meth:`run` before its next step (safe from any thread)."""
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def stop(self) -> None:
        """End a running :meth:`run` after its current step; ``run()`` again continues."""
        self._stop.set()
        self._running.set()

    def set_env(self, env) -> None:
        """Continue in another environment (e.g. the robot); the agent keeps what it learned."""
        with self.lock:
            self.env = _checked_env(env, self.agent)
            self._need_reset = True

    def add_episodes(self, count: int) -> None:
        """Allow ``count`` more episodes (the dashboard's "keep going")."""
        self.episodes += check_int("count", count, 1)

    # --- running --------------------------------------------------------------------------

    def step(self) -> StepRecord | None:
        """Take one step (starting an episode if needed); ``None`` when the experiment is done."""
        with self.lock:
            if self.done:
                return None
            if self._need_reset:
                self._begin_episode()
            try:
                transition, td_error = self.agent.step(self.env)
            except NothingQueued:
                raise  # a human trainer still waiting for the person: the episode goes on
            except Exception:
                # The environment is in an unknown state (a robot fault, say): the next
                # step asks a robot where it really is, and the episode goes on from there.
                self._need_reset = True
                raise
            self.step_in_episode += 1
            self.total_steps += 1
            self._episode_reward += transition.reward
            epsilon = self.agent.policy.parameters().get("epsilon", _NAN)
            self.history.append(self.episode, transition, td_error, epsilon)
            record = StepRecord(self.episode, self.step_in_episode, transition, td_error)
            for callback in self.step_observers:
                callback(self, record)
            if transition.terminated or transition.truncated or self.step_in_episode >= self.steps:
                self._end_episode()
            return record

    def _end_episode(self) -> None:
        total, episode = self._episode_reward, self.episode
        self.episode_rewards.append(total)
        self.episode += 1
        self.step_in_episode = 0
        self._episode_reward = 0.0
        self._need_reset = True
        for callback in self.episode_observers:
            callback(self, episode, total)
        if not self.done:
            # Start the next episode now, so the environment (and its drawing) already
            # shows where the next step begins. A failing reset (a robot fault) is
            # retried, and raised, by the next step.
            try:
                self._begin_episode()
            except Exception:
                self._need_reset = True

    def _begin_episode(self) -> None:
        seed = None if self._seeded else self.seed
        state, info = self.env.reset(seed=seed)
        self._seeded = True
        self.agent.begin_episode(state, info)
        self._need_reset = False

    def remaining_steps(self) -> int:
        """Steps left at most (the episodes may end earlier)."""
        return max(0, (self.episodes - self.episode) * self.steps - self.step_in_episode)

    def run(self, max_steps: int | None = None) -> History:
        """Run until done, stopped, or ``max_steps`` more steps; returns the history.

        Waits while paused. Always bounded: at most ``episodes × steps`` steps.
        """
        self._stop.clear()
        budget = self.remaining_steps() if max_steps is None else min(
            check_int("max_steps", max_steps, 0), self.remaining_steps())
        bar = _progress_bar(budget) if self.progress else None
        try:
            for _ in range(budget):
                if not self._running.is_set():  # is_set() is cheaper than wait() when running
                    self._running.wait()
                if self._stop.is_set() or self.step() is None:
                    break
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        return self.history


def _checked_env(env, agent: Agent):
    """An environment must have Gymnasium's reset() and step(), and fit the agent's tables."""
    if not isinstance(env, contracts.Environment):
        raise ValueError(f"env must be an environment with reset() and step(), such as "
                         f"cl.CrawlerSim() or cl.GridWorld(5, 5); got {env!r}")
    check_agent_fits(agent, env)
    return env


def _progress_bar(total: int):
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="step")
