"""A learning session without widgets: the dashboard's settings and learning objects.

:class:`LearningSession` owns what the dashboard used to keep in its sliders:
the policy, the algorithm, α, γ, ε (and its decay), the temperature, λ, VDBE's
σ, the initial Q-value, the steps per episode and whether learning is on. It
also owns the Q-table, the policies, the learner, the agent and the
experiment, and it can reset, record and replay a demonstration, switch the
environment and save or load the Q-table.

It imports no widgets, so lessons and tests drive it where ipywidgets is not
installed. A setting is a plain attribute that checks its value and applies it
at once (``session.alpha = 0.3`` changes the running learner); whoever wants to
hear about changes calls :meth:`LearningSession.observe` (the dashboard links
its sliders this way, both directions). Events that are not settings come the
same way under their own names: ``"message"`` (a line for the status), ``"reset"``
and ``"environment"`` (the views start again).

Example::

    session = LearningSession(cl.CrawlerSim(noise=1.0), seed=0)
    session.epsilon = 0.2
    session.run(300)
    session.Q.values
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from crawlerlib import contracts
from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.learning.agent import Agent
from crawlerlib.learning.experiment import Experiment, History
from crawlerlib.learning.learners import LEARNERS, learner_info
from crawlerlib.learning.learners import RANGES as LEARNER_RANGES
from crawlerlib.learning.policies import RANGES as POLICY_RANGES
from crawlerlib.learning.policies import EpsilonGreedy, Greedy, HumanTrainer, NothingQueued, Softmax
from crawlerlib.learning.qtable import QTable
from crawlerlib.ui.environments import SERIAL, Environments
from crawlerlib.worlds.actions import N_ACTIONS, Action

POLICIES = ("ε-greedy", "Softmax", "Greedy", "Human trainer", "VDBE")
#: Policies that also watch the steps (an observer of the agent as well as its policy).
WATCHING = ("VDBE",)
#: The label of model-based learning (value iteration on the rewards seen so far).
MODEL_BASED = "Model-based"
#: The registry's learner names (``cl.LAB_SETTINGS`` and ``batch_run`` use them) → the labels shown.
LAB_ALGORITHMS = {info.name: info.label for info in LEARNERS.values()}
LAB_ALGORITHMS["model_based"] = MODEL_BASED
#: The algorithms, by label: every learner of the registry (:data:`crawlerlib.learning.learners.LEARNERS`),
#: then model-based learning.
ALGORITHMS = tuple(info.label for info in LEARNERS.values()) + (MODEL_BASED,)
WITH_LAMBDA = tuple(info.label for info in LEARNERS.values() if info.needs_lambda)
#: The settings' ranges (the ends the sliders show); a value outside is refused (a slider would clamp it).
RANGES = {**{name: LEARNER_RANGES[name].shown for name in ("alpha", "gamma", "lam")},
          **{name: POLICY_RANGES[name].shown for name in ("epsilon", "temperature", "decay_rate")},
          "sigma": (0.1, 100.0)}
DECAYS = ("constant", "exponential", "linear")
#: VDBE's σ to start with (Tokic 2010; the Teachingbox's default): a change of Q of about
#: σ ticks counts as "still learning".
VDBE_SIGMA = 1.0
#: The session keeps at most this many steps of the experiment's history (memory stays bounded).
HISTORY_LIMIT = 50_000
#: How many recent rewards the session keeps (for the reward plot).
REWARDS_KEPT = 2000
#: The defaults where ``cl.LAB_SETTINGS`` is not there (an older crawlerlib).
FALLBACK_DEFAULTS = {"algorithm": "Q-learning", "alpha": 0.5, "gamma": 0.9, "epsilon": 0.3, "initial": None}


def lab_defaults() -> dict:
    """The starting settings: the lab's (``cl.LAB_SETTINGS``) where they exist."""
    try:
        from crawlerlib.learning.settings import LAB_SETTINGS
    except ImportError:
        return dict(FALLBACK_DEFAULTS)
    defaults = dict(FALLBACK_DEFAULTS)
    algorithm = LAB_ALGORITHMS.get(str(LAB_SETTINGS.get("algorithm")))
    if algorithm is not None:
        defaults["algorithm"] = algorithm
    for key in ("alpha", "gamma", "epsilon"):
        low, high = RANGES[key]
        value = LAB_SETTINGS.get(key)
        if isinstance(value, (int, float)) and low <= value <= high:
            defaults[key] = float(value)
    if isinstance(LAB_SETTINGS.get("initial"), (int, float)):
        defaults["initial"] = float(LAB_SETTINGS["initial"])
    return defaults


def make_learner(algorithm: str, Q, *, alpha: float, gamma: float, lam: float, policy=None):
    """The learner (an agent observer) for an algorithm's label in :data:`ALGORITHMS`.

    ``policy`` is the agent's policy: Expected SARSA averages over its next action.
    """
    check_choice("algorithm", algorithm, ALGORITHMS)
    if algorithm == MODEL_BASED:
        from crawlerlib.learning.model_based import ModelBasedLearner

        return ModelBasedLearner(Q, gamma=min(gamma, 0.999))
    return learner_info(algorithm).make(Q, alpha=alpha, gamma=gamma, lam=lam, policy=policy)


def check_q_table(Q, world) -> None:
    """Refuse ``Q`` unless it is a QTable for a grid of ``world``'s size."""
    if not isinstance(Q, QTable):
        raise ValueError(f"Q must be a QTable (e.g. cl.QTable(env)), got {type(Q).__name__}")
    if (Q.rows, Q.cols) != (world.rows, world.cols):
        raise ValueError(f"Q is for a {Q.rows} × {Q.cols} world, this world is "
                         f"{world.rows} × {world.cols}: make it with cl.QTable(env) for this env")


def check_environment(env) -> None:
    """Refuse anything that is not a grid-shaped environment to learn in (:class:`contracts.TabularWorld`)."""
    lacking = contracts.missing(env, contracts.TabularWorld)
    if lacking:
        raise ValueError("env must be an environment to learn in, such as cl.CrawlerSim() or "
                         f"cl.GridWorld(5, 5), got {env!r} (it has no {', '.join(lacking)})")


def _boolean(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


#: How each setting is checked: value → the checked value (a ValueError names the setting).
_CHECKS: dict[str, Callable] = {
    "policy": lambda v: check_choice("policy", v, POLICIES),
    "algorithm": lambda v: check_choice("algorithm", v, ALGORITHMS),
    "decay": lambda v: check_choice("decay", v, DECAYS),
    "decay_steps": lambda v: check_int("decay_steps", v, 1),
    "initial": lambda v: check_number("initial", v),
    "steps": lambda v: check_int("steps", v, 1, 10**7),
    "learning": lambda v: _boolean("learning", v),
    **{name: (lambda v, n=name: check_number(n, v, *RANGES[n])) for name in RANGES},
}
SETTINGS = tuple(_CHECKS)


class _Setting:
    """A session attribute that checks its value, applies it and tells the observers."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, session, owner=None):
        if session is None:
            return self
        return session._values[self.name]

    def __set__(self, session, value) -> None:
        session._set(self.name, _CHECKS[self.name](value))


class LearningSession:
    """Learn in an environment; the settings act on the running learner at once.

    Args:
        env: the environment to learn in (e.g. ``cl.CrawlerSim(noise=1.0)``).
        Q: a QTable to go on learning (default: a new one with ``initial``).
        policy: one of :data:`POLICIES`.
        algorithm: one of :data:`ALGORITHMS` (default: the lab's, ``cl.LAB_SETTINGS``).
        alpha, gamma, epsilon, temperature, lam, sigma: the starting values (within
            :data:`RANGES`); α, γ and ε default to the lab's settings.
        initial: the Q-table's initial value (used again by :meth:`reset`; default: the
            lab's, or the initial value of the ``Q`` given).
        steps: steps per episode.
        seed: seed of the environment and the policies (reproducible runs).
        virtual_options: options of the virtual robot (e.g. ``{"move_time": 0}``).

    Attributes:
        Q, agent, learner, experiment: the learning objects (take ``lock`` to change them).
        policies: the policy objects, by name; ``agent.policy`` is the one in use.
        environments: the simulation and the robots (:class:`~crawlerlib.ui.environments.Environments`).
        rewards: the recent rewards.
        demonstration: the recorded :class:`~crawlerlib.learning.experiment.History` (or ``None``).
    """

    policy = _Setting()
    algorithm = _Setting()
    alpha = _Setting()
    gamma = _Setting()
    epsilon = _Setting()
    decay = _Setting()
    decay_rate = _Setting()
    decay_steps = _Setting()
    temperature = _Setting()
    lam = _Setting()
    sigma = _Setting()
    initial = _Setting()
    steps = _Setting()
    learning = _Setting()

    def __init__(self, env, *, Q=None, policy: str = "ε-greedy", algorithm: str | None = None,
                 alpha: float | None = None, gamma: float | None = None, epsilon: float | None = None,
                 temperature: float = 1.0, lam: float = 0.8, sigma: float = VDBE_SIGMA,
                 initial: float | None = None, steps: int = 10_000, seed: int | None = None,
                 virtual_options: dict | None = None) -> None:
        check_environment(env)
        lab = lab_defaults()
        values = {"policy": policy, "algorithm": lab["algorithm"] if algorithm is None else algorithm,
                  "alpha": lab["alpha"] if alpha is None else alpha,
                  "gamma": lab["gamma"] if gamma is None else gamma,
                  "epsilon": lab["epsilon"] if epsilon is None else epsilon,
                  "decay": "constant", "decay_rate": 0.01, "decay_steps": 1000,
                  "temperature": temperature, "lam": lam, "sigma": sigma, "steps": steps,
                  "learning": True}
        if Q is not None:
            check_q_table(Q, env)
        if initial is None:
            initial = lab["initial"] if Q is None else None
        if initial is None:
            initial = Q.initial if Q is not None else 0.0
        values["initial"] = initial
        self._values = {name: _CHECKS[name](value) for name, value in values.items()}
        if seed is not None:
            check_int("seed", seed, 0)
        self.seed = seed
        self._observers: list[tuple[Callable, frozenset | None]] = []
        self._step_observers: list[Callable] = []
        self.lock = threading.RLock()
        self.environments = Environments(env, virtual_options=virtual_options)
        self.Q = Q if Q is not None else QTable(env, self._values["initial"])
        self.policies = {
            "ε-greedy": EpsilonGreedy(self.Q, self.epsilon, seed=seed),
            "Softmax": Softmax(self.Q, self.temperature, seed=self._seed(1)),
            "Greedy": Greedy(self.Q, seed=self._seed(2)),
            "Human trainer": HumanTrainer(self.Q, seed=self._seed(3)),
            "VDBE": self._new_vdbe(),
        }
        self.agent = Agent(self.policies[self.policy])
        self.learner = self._new_learner()
        self.agent.add_observer(self.learner)
        if self.policy in WATCHING:
            self.agent.add_observer(self.agent.policy)
        self.rewards: deque = deque(maxlen=REWARDS_KEPT)
        self.demonstration: History | None = None
        self.recording = False
        self.fit = None  # the last fit of the simulator (cl.fit_crawler's FitResult)
        self._robot_measured = None  # (table, counts) of the last robot used
        self.experiment = self._new_experiment(env)

    def _seed(self, offset: int) -> int | None:
        return None if self.seed is None else self.seed + offset

    def _new_vdbe(self):
        """A VDBE policy with every state's ε back at its start."""
        from crawlerlib.learning.vdbe import VDBE

        return VDBE(self.Q, sigma=self.sigma, seed=self._seed(4))

    def _new_learner(self):
        return make_learner(self.algorithm, self.Q, alpha=self.alpha, gamma=self.gamma, lam=self.lam,
                            policy=self.agent.policy)

    def _new_experiment(self, env) -> Experiment:
        experiment = Experiment(self.agent, env, episodes=10**9, steps=self.steps, seed=self.seed,
                                history_limit=HISTORY_LIMIT)
        experiment.add_step_observer(self._on_step)
        return experiment

    def __repr__(self) -> str:
        return (f"LearningSession({self.environments.kind}, {self.algorithm}, {self.policy}, "
                f"{self.experiment.total_steps} steps)")

    # --- observing --------------------------------------------------------------------------

    def observe(self, callback: Callable[[dict], None], names=None) -> None:
        """Call ``callback(change)`` after a setting or an event changes.

        ``change`` is a dict with ``"name"``, ``"old"`` and ``"new"`` (as traitlets and
        ipywidgets send). ``names``: one name or several (default: every name).
        """
        if not callable(callback):
            raise ValueError(f"callback must be callable, got {callback!r}")
        if isinstance(names, str):
            names = (names,)
        self._observers.append((callback, None if names is None else frozenset(names)))

    def unobserve(self, callback: Callable) -> None:
        """Stop calling ``callback``."""
        self._observers = [(c, n) for c, n in self._observers if c is not callback]

    def _emit(self, name: str, old, new) -> None:
        for callback, names in list(self._observers):
            if names is None or name in names:
                callback({"name": name, "old": old, "new": new, "owner": self})

    def say(self, message: str) -> None:
        """Send a line for the status (the ``"message"`` event)."""
        self._emit("message", None, message)

    def add_step_observer(self, callback: Callable) -> None:
        """Call ``callback(experiment, record)`` after every step, in every experiment to come."""
        self._step_observers.append(callback)

    # --- settings ---------------------------------------------------------------------------

    def _set(self, name: str, value) -> None:
        old = self._values[name]
        if old == value and type(old) is type(value):
            return
        with self.lock:
            self._values[name] = value
            getattr(self, f"_apply_{name}")(value)
        self._emit(name, old, value)

    def _apply_policy(self, name: str) -> None:
        self._use_policy(self.policies[name])

    def _use_policy(self, policy) -> None:
        """Act with ``policy``; a policy that watches the steps (VDBE) is an observer only while in use."""
        old = self.agent.policy
        if old in self.agent.observers:
            self.agent.remove_observer(old)
        self.agent.policy = policy
        if policy is self.policies["VDBE"]:
            self.agent.add_observer(policy)
        if hasattr(self.learner, "policy") and callable(getattr(policy, "probabilities", None)):
            self.learner.policy = policy  # Expected SARSA averages over the policy in use
        self.agent.forget_next_action()  # the new policy chooses the next action itself

    def _apply_algorithm(self, name: str) -> None:
        learner = self._new_learner()
        if self.learner in self.agent.observers:
            self.agent.remove_observer(self.learner)
            self.agent.add_observer(learner)
            self.agent.forget_next_action()
        self.learner = learner

    def _apply_alpha(self, value: float) -> None:
        if hasattr(self.learner, "alpha"):
            self.learner.alpha = value

    def _apply_gamma(self, value: float) -> None:
        if hasattr(self.learner, "gamma"):
            self.learner.gamma = value

    def _apply_lam(self, value: float) -> None:
        if hasattr(self.learner, "lam"):
            self.learner.lam = value

    def _apply_epsilon(self, value: float) -> None:
        self.policies["ε-greedy"].restart_decay(value)  # a linear decay starts again from the new ε

    def _apply_decay(self, value: str) -> None:
        self.policies["ε-greedy"].decay = value

    def _apply_decay_rate(self, value: float) -> None:
        self.policies["ε-greedy"].decay_rate = value

    def _apply_decay_steps(self, value: int) -> None:
        self.policies["ε-greedy"].decay_steps = value

    def _apply_temperature(self, value: float) -> None:
        self.policies["Softmax"].temperature = value

    def _apply_sigma(self, value: float) -> None:
        self.policies["VDBE"].sigma = value

    def _apply_steps(self, value: int) -> None:
        self.experiment.steps = value

    def _apply_initial(self, value: float) -> None:
        if np.all(self.Q.values == self.Q.initial):  # nothing learned yet: use it now
            self.Q.reset(float(value))
            self.say(f"every Q-value starts at {value:g}")
        else:
            self.say(f"the initial Q-value {value:g} is used after Reset; what was learned stays")

    def _apply_learning(self, on: bool) -> None:
        watching = self.learner in self.agent.observers
        if on and not watching:
            self.agent.add_observer(self.learner)
            if contracts.hears_episodes(type(self.learner)):
                self.learner.begin_episode()  # no traces from before the pause in learning
        elif not on and watching:
            self.agent.remove_observer(self.learner)
        self.agent.forget_next_action()

    # --- stepping ---------------------------------------------------------------------------

    @property
    def env(self):
        """The environment learned in now."""
        return self.experiment.env

    @property
    def waiting(self) -> bool:
        """Whether the human trainer acts and has no move queued."""
        policy = self.agent.policy
        return isinstance(policy, HumanTrainer) and not policy.queue

    def step(self):
        """One step of the experiment; ``None`` when the human trainer waits for a move."""
        human = self.policies["Human trainer"]
        with self.lock:
            policy = self.agent.policy
            if policy is human and not human.queue:
                record = None
            else:
                try:
                    record = self.experiment.step()
                except NothingQueued:
                    record = None  # every queued move was impossible: wait for the next push
        if policy is human and human.skipped:
            names = ", ".join(Action(a).name for a in human.skipped)
            human.skipped.clear()
            self.say(f"skipped {names}: not possible from {self.env.label(self.env.state)}")
        return record

    def run(self, steps: int) -> int:
        """Take up to ``steps`` steps; returns the steps taken (fewer if the human trainer waits)."""
        steps = check_int("steps", steps, 0)
        taken = 0
        for _ in range(steps):
            if self.step() is None:
                break
            taken += 1
        return taken

    def _on_step(self, experiment, record) -> None:
        """Step observer (inside the step, under the lock)."""
        transition = record.transition
        self.rewards.append(float(transition.reward))
        if self.recording:
            epsilon = contracts.loggable_parameters(self.agent.policy).get("epsilon", np.nan)
            self.demonstration.append(record.episode, transition, record.td_error, epsilon)
        for callback in self._step_observers:
            callback(experiment, record)

    def push(self, action) -> None:
        """Queue a move for the human trainer (switching to it)."""
        self.policy = "Human trainer"
        self.policies["Human trainer"].push(action)

    def evaluate_greedily(self) -> None:
        """Greedy policy and learning off: how good is what was learned?"""
        self.learning = False
        self.policy = "Greedy"

    def reset(self) -> None:
        """Forget everything learned: Q back to its initial value, fresh policies and a fresh episode."""
        with self.lock:
            self.Q.reset(float(self.initial))
            for policy in self.policies.values():
                if isinstance(policy, HumanTrainer):
                    policy.clear()
            self.policies["ε-greedy"].restart_decay(self.epsilon)
            vdbe = self._new_vdbe()  # every state's ε back at its start
            in_use = self.agent.policy is self.policies["VDBE"]
            self.policies["VDBE"] = vdbe
            if in_use:
                self._use_policy(vdbe)
            self._apply_algorithm(self.algorithm)
            self.experiment = self._new_experiment(self.environments.env)
            self.rewards.clear()
        self._emit("reset", None, self.experiment)

    # --- demonstrations ---------------------------------------------------------------------

    def record(self, on: bool = True) -> None:
        """Start (or stop) recording a demonstration: every step from now on is kept."""
        on = _boolean("on", on)
        with self.lock:
            if on and not self.recording:
                self.demonstration = History()
            old, self.recording = self.recording, on
        self._emit("recording", old, on)

    def replay(self) -> int:
        """Let the learner learn from the recorded demonstration again; returns its length."""
        if self.demonstration is None or len(self.demonstration) == 0:
            raise ValueError("no demonstration recorded yet: press Record, make some moves, "
                             "press Record again")
        with self.lock:
            return self.demonstration.replay_into(self.learner)

    # --- environments -----------------------------------------------------------------------

    def use_environment(self, kind: str, *, port: str | None = None, baudrate: int = 19200):
        """Switch to another environment (``Environments.use``), keeping the Q-table."""
        with self.lock:
            self._remember_robot()
            env = self.environments.use(kind, port=port, baudrate=baudrate)
            if (env.rows, env.cols) != (self.Q.rows, self.Q.cols):
                self.environments.disconnect()
                raise ValueError(f"the {kind} is {env.rows} × {env.cols} but the Q-table is "
                                 f"{self.Q.rows} × {self.Q.cols}")
            self.experiment.set_env(env)
        self._emit("environment", None, env)
        return env

    def set_surface(self, surface: str) -> None:
        """Put the simulated or the virtual robot on ``"tar"`` or ``"grass"`` (learning goes on)."""
        with self.lock:
            self.environments.set_surface(surface)
        self._emit("surface", None, surface)

    def _remember_robot(self) -> None:
        """Keep what the robot in use has measured (for a fit after switching away)."""
        data = measurements(self.env)
        if data is not None and data[1].sum() > 0:
            self._robot_measured = data

    def robot_measurements(self):
        """``(table, counts)`` measured on the robot in use (or the last one used): the mean
        reward of every move ``(rows, cols, 4)``, NaN where never tried, and how often each
        move was tried; ``None`` if no robot has measured anything yet."""
        with self.lock:
            data = measurements(self.env)
        if data is not None and data[1].sum() > 0:
            return data
        return self._robot_measured

    def fit_simulator(self, *, seed: int | None = None):
        """Fit the simulator to what the robot measured (``cl.fit_crawler``) and keep it as the
        fitted simulation (:meth:`offer_fit`); returns the fit's result.

        Args:
            seed: the search's seed (default: the session's seed, or 0).

        Raises:
            ValueError: when no robot has measured anything yet.
        """
        from crawlerlib.worlds.fitting import fit_crawler

        table, counts = self.fit_data()
        result = fit_crawler(table, counts=counts, seed=(self.seed or 0) if seed is None else seed)
        self.offer_fit(result)
        return result

    def fit_data(self):
        """``(table, counts)`` to fit the simulator to (:meth:`robot_measurements`).

        Raises:
            ValueError: when no robot has measured anything yet, saying how to measure.
        """
        data = self.robot_measurements()
        if data is None:
            raise ValueError("nothing measured on a robot yet: choose the Virtual robot or the Serial "
                             "robot in the Environment tab, let it move (Start, or the human "
                             "trainer's keys), then press Fit simulator")
        return data

    def offer_fit(self, result) -> None:
        """Keep a fit of the simulator (``cl.fit_crawler``'s result) as the fitted simulation."""
        with self.lock:
            self.fit = result
            self.environments.fitted = result.sim

    @property
    def on_serial_robot(self) -> bool:
        return self.environments.kind == SERIAL

    # --- files ------------------------------------------------------------------------------

    def save(self, path):
        """Save the Q-table (``.npz``); returns the path written."""
        with self.lock:
            return self.Q.save(path)

    def load(self, path) -> None:
        """Load a Q-table into this one (same grid size); learning goes on from it."""
        loaded = QTable.load(path, self.env)
        with self.lock:
            self.Q.values[...] = loaded.values

    def close(self) -> None:
        """Disconnect any robot."""
        self.environments.close()


def measurements(env):
    """``(table (rows, cols, 4) with NaN where never tried, counts)`` of a robot, else ``None``."""
    counts = getattr(env, "move_counts", None)
    sums = getattr(env, "reward_sums", None)
    if counts is None or sums is None:
        return None
    counts = np.array(counts, dtype=np.int64).reshape(env.rows, env.cols, N_ACTIONS)
    sums = np.asarray(sums, dtype=float).reshape(env.rows, env.cols, N_ACTIONS)
    with np.errstate(invalid="ignore", divide="ignore"):
        table = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return table, counts
