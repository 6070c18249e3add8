"""The learning dashboard (lessons 03–05): watch the robot learn and change α, γ, ε while it does.

``cl.ui.LearningDashboard(env)`` is the paper's lab in a notebook: the robot
drawn as it moves, its reward table filling in, the reward per step with a
running average, and the learned gait against the best gait — while sliders
for ε, temperature, α, γ and λ act on the running learner. Learning runs in a
background thread (:class:`~crawlerlib.ui.runner.Runner`), so the notebook
stays responsive; the pictures are redrawn at most 20 times a second.

Tabs: *Policy* (ε-greedy with decay, Softmax, Greedy, Human trainer),
*Algorithm* (every learner of the registry ``learners.LEARNERS``: Q-learning, SARSA, Expected SARSA, Q(λ),
SARSA(λ); and model-based value iteration;
the initial Q value), *Human trainer* (move buttons; the arrow keys and W A S D
over the robot; record a demonstration and replay it into the learner),
*Environment* (Simulation, Virtual robot, Serial robot, and the surface; the
Q-table stays, so a policy learned in simulation is tried on the robot) and
*Files* (save and load the Q-table; fit the simulator to what a robot measured).

Every button has a method: ``start()``, ``pause()``, ``step()``, ``reset()``,
``run(steps)`` (bounded and synchronous, for notebooks run without a
browser), ``push(action)``, ``use_environment(kind)``, ``close()``.

Behind the widgets is a :class:`~crawlerlib.ui.session.LearningSession`
(``dashboard.session``): it holds the settings and the learning objects, and
the widgets only show and change its settings (linked both ways) and draw.
"""

from __future__ import annotations

import threading
import time
import weakref

import ipywidgets as widgets
import numpy as np

from crawlerlib import contracts, draw
from crawlerlib._validate import check_choice, check_number
from crawlerlib.learning.evaluation import greedy_cycle
from crawlerlib.learning.policies import Greedy, HumanTrainer
from crawlerlib.ui.editor import BestGaitCache, RewardEditor
from crawlerlib.ui.environments import (
    BAUDRATES,
    FITTED,
    GROUNDS,
    KINDS,
    SERIAL,
    SIMULATION,
    VIRTUAL,
    PoseDrawer,
    serial_ports,
)
from crawlerlib.ui.events import KeyArea
from crawlerlib.ui.runner import Runner
from crawlerlib.ui.session import (  # noqa: F401 - the dashboard's names since before the session
    ALGORITHMS,
    DECAYS,
    FALLBACK_DEFAULTS,
    HISTORY_LIMIT,
    LAB_ALGORITHMS,
    MODEL_BASED,
    POLICIES,
    RANGES,
    VDBE_SIGMA,
    WATCHING,
    WITH_LAMBDA,
    LearningSession,
    check_environment,
    lab_defaults,
    make_learner,
)
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.labels import parse_cell

#: The γ slider's stops: round values (a continuous slider lands on 0.504), and the far-sighted end.
GAMMAS = tuple(round(0.05 * i, 2) for i in range(20)) + (0.97, 0.98, 0.99, 0.995, 0.999)
#: Steps per second the speed slider offers; 0 means as fast as possible.
SPEEDS = (("1", 1), ("2", 2), ("5", 5), ("10", 10), ("20", 20), ("50", 50), ("100", 100),
          ("1000", 1000), ("max", 0))
#: The tabs, in order.
TABS = ("Policy", "Algorithm", "Human trainer", "Environment", "Files")
#: What to try when learning gets stuck, shown under the speed slider.
STUCK_HINT = ("Stuck in a poor gait? Raise ε, or set initial Q to 20 (optimistic, Algorithm tab) "
              "and press Reset.")
#: The same for the compact layout (less room).
STUCK_HINT_SHORT = "Stuck in a poor gait? Raise ε, or initial Q 20 (Algorithm) and Reset."
#: The dashboard's layouts: ``"full"`` (tabs and the live reward table beside the pictures) and
#: ``"compact"`` (for a lecture: the pictures beside one short row of sliders, the rest folded).
LAYOUTS = ("full", "compact")
#: The session's settings each widget shows and changes (linked both ways).
LINKED = {"policy_dropdown": "policy", "algorithm_dropdown": "algorithm", "alpha_slider": "alpha",
          "gamma_slider": "gamma", "lambda_slider": "lam", "epsilon_slider": "epsilon",
          "decay_dropdown": "decay", "decay_rate_slider": "decay_rate",
          "decay_steps_slider": "decay_steps", "temperature_slider": "temperature",
          "sigma_slider": "sigma", "initial_field": "initial", "episode_steps": "steps",
          "learning_toggle": "learning"}


def _default_env():
    from crawlerlib.worlds.crawler import CrawlerSim

    return CrawlerSim(noise=1.0, seed=0)


class LearningDashboard:
    """Learn in an environment with live controls, pictures and an environment switch.

    Args:
        env: the simulation to learn in (default: ``CrawlerSim(noise=1.0)``).
        Q: a QTable to go on learning (default: a new one with ``initial``).
        policy: one of :data:`POLICIES`.
        algorithm: one of :data:`ALGORITHMS` (default: the lab's, ``cl.LAB_SETTINGS``).
        alpha, gamma, epsilon, temperature, lam: the starting values of the sliders
            (within their ranges, :data:`RANGES`; γ up to 0.999). α, γ and ε default to
            the lab's settings (``cl.LAB_SETTINGS``).
        initial: the Q-table's initial value (used again by *reset*; default: the lab's,
            or the initial value of the ``Q`` given).
        steps: steps per episode; at its end the robot starts again in the start cell
            (the paper's lab: one episode of 300 steps).
        speed: steps per second (``None``: as fast as possible).
        seed: seed of the environment and the policies (reproducible runs).
        name: a new dashboard with the same name closes this one (re-running a cell).
        virtual_options: options of the virtual robot (e.g. ``{"move_time": 0}``).
        layout: ``"full"`` (tabs, and the live reward table beside the pictures) or
            ``"compact"`` for a lecture: the robot, the reward curve and the gait bars beside
            one short row of sliders (speed, ε, α, γ), the tabs and the table folded away
            underneath; made to fit a 1024 × 768 screen (the browser tests check it).
        font_scale: text and drawings this many times larger (a projector: 1.5; 0.5 to 3).

    Attributes:
        session: the :class:`~crawlerlib.ui.session.LearningSession` behind the widgets: its
            settings (``session.alpha = 0.3``) move the sliders, and the sliders set them.
        Q, agent, learner, experiment: the session's learning objects (take ``lock`` to change them).
        policies: the four policy objects, by name; ``policy`` is the one in use.
        editor: the live reward table (:class:`RewardEditor`) with the Q-values tab.
        runner: the background :class:`Runner`.
        rewards: the recent rewards (for the plot).

    The defaults are the lab's settings, chosen for a first run: Start, and the learned gait
    soon walks forward (``tests/ui/test_ui_dashboard.py`` checks how often, over seeds).
    Steer the human trainer with the buttons, or with the arrow keys and W A S D while the
    mouse pointer is over the robot.

    Example::

        dashboard = cl.ui.LearningDashboard(cl.CrawlerSim(noise=1.0), alpha=0.5)
        dashboard            # show it; press Start
        dashboard.run(300)   # or learn 300 steps without a browser
    """

    _instances: dict[str, weakref.ref] = {}


    _instances: dict[str, weakref.ref] = {}

    def __init__(self, env=None, *, Q=None, policy: str = "ε-greedy", algorithm: str | None = None,
                 alpha: float | None = None, gamma: float | None = None, epsilon: float | None = None,
                 temperature: float = 1.0, lam: float = 0.8, initial: float | None = None,
                 steps: int = 10_000, speed: float | None = 20, seed: int | None = None,
                 name: str = "LearningDashboard", virtual_options: dict | None = None,
                 layout: str = "full", font_scale: float = 1.0) -> None:
        env = _default_env() if env is None else env
        check_environment(env)
        if speed is not None:
            check_number("speed", speed, 0, 1000)
        check_choice("layout", layout, LAYOUTS)
        # every setting is checked by the session, before any widget is built
        self.session = LearningSession(env, Q=Q, policy=policy, algorithm=algorithm, alpha=alpha,
                                       gamma=gamma, epsilon=epsilon, temperature=temperature, lam=lam,
                                       initial=initial, steps=steps, seed=seed,
                                       virtual_options=virtual_options)
        self.layout = layout
        self.font_scale = check_number("font_scale", font_scale, 0.5, 3.0)
        # the drawings' size (before the zoom): in the compact layout two of them side by side
        # fit a 1024 px wide screen even at font_scale 1.5
        self._size = {"width": 275, "height": 140} if layout == "compact" else {"width": 380, "height": 170}
        self._plot_height = 110 if layout == "compact" else 130
        self._close_previous(name)
        self.name = name
        self._best = BestGaitCache()
        self._poses = PoseDrawer(env.rows, env.cols)
        self._last_transition = None
        self._fresh = True  # nothing stepped since the start, a Reset or a switch of environment
        self._syncing = False
        self._message = ""  # the last event's line (HTML), shown after the state in the status line
        self._rate = (time.monotonic(), 0, None)  # (time, steps, steps per second) for the read-out
        self.editor = RewardEditor(GridWorld(env.rows, env.cols, max_steps=None), Q=self.Q, live=True,
                                   editing=False, zoom=self.font_scale)
        self.session.add_step_observer(self._on_step)
        self._build(speed)
        self.session.observe(self._on_session)
        self.runner = Runner(self._step_once, self.redraw, on_error=self._show_error,
                             on_state=self._on_runner_state, speed=speed or None, name=name)
        LearningDashboard._instances[name] = weakref.ref(self)
        self._closed = False
        self.redraw()

    @classmethod
    def _close_previous(cls, name: str) -> None:
        ref = cls._instances.pop(name, None)
        previous = ref() if ref is not None else None
        if previous is not None:
            previous.close()

    # --- the session's objects --------------------------------------------------------------

    Q = property(lambda self: self.session.Q, doc="The Q-table learned into.")
    agent = property(lambda self: self.session.agent, doc="The agent (policy and observers).")
    learner = property(lambda self: self.session.learner, doc="The learner in use.")
    experiment = property(lambda self: self.session.experiment, doc="The running experiment.")
    policies = property(lambda self: self.session.policies, doc="The policy objects, by name.")
    environments = property(lambda self: self.session.environments, doc="The simulation and the robots.")
    rewards = property(lambda self: self.session.rewards, doc="The recent rewards (for the plot).")
    demonstration = property(lambda self: self.session.demonstration, doc="The recorded demonstration.")
    lock = property(lambda self: self.session.lock, doc="Take it to change the learning objects.")
    seed = property(lambda self: self.session.seed, doc="The seed of the environment and the policies.")
    fit = property(lambda self: self.session.fit, doc="The last Fit simulator result.")

    # --- widgets ----------------------------------------------------------------------------

    def _build(self, speed):
        s = self.session
        policy, algorithm, alpha, gamma, epsilon = s.policy, s.algorithm, s.alpha, s.gamma, s.epsilon
        temperature, lam, initial, steps = s.temperature, s.lam, s.initial, s.steps
        compact = self.layout == "compact"
        scale = self.font_scale
        label_width = (50 if compact else 100) * scale
        slider = dict(continuous_update=True, style={"description_width": f"{label_width:.0f}px"},
                      layout=widgets.Layout(width="205px" if compact else f"{250 + label_width:.0f}px"))
        # Controls
        self.start_button = widgets.Button(description="Start", icon="play", button_style="success")
        self.pause_button = widgets.Button(description="Pause", icon="pause")
        self.step_button = widgets.Button(description="Step", icon="step-forward")
        self.reset_button = widgets.Button(description="Reset", icon="undo", button_style="warning",
                                           tooltip="forget everything learned (Q back to its initial value)")
        self.speed_slider = widgets.SelectionSlider(options=SPEEDS, value=_nearest_speed(speed),
                                                    description="steps/s", **slider)
        self.learning_toggle = widgets.ToggleButton(value=True, description="Learning on",
                                                    icon="graduation-cap",
                                                    tooltip="off: the agent acts but nothing is learned")
        self.episode_steps = widgets.BoundedIntText(value=steps, min=1, max=10**7,
                                                    description="steps/episode",
                                                    style={"description_width": "100px"},
                                                    layout=widgets.Layout(width="200px"))
        # Fixed heights: a line that appears or changes never pushes the controls down.
        line = f"{22 * scale:.0f}px"
        self.counter = widgets.HTML(layout=widgets.Layout(min_height=line))
        self.status = widgets.HTML(layout=widgets.Layout(min_height=line))
        hint = (f'<div style="line-height:1.35;color:#616161">'
                f'{draw.escape(STUCK_HINT_SHORT if compact else STUCK_HINT)}</div>')
        self.hint = widgets.HTML(hint, layout=widgets.Layout(min_height=line))
        # Policy
        self.policy_dropdown = widgets.Dropdown(options=POLICIES, value=policy, description="policy")
        self.epsilon_slider = widgets.FloatSlider(value=epsilon, min=0, max=1, step=0.01,
                                                  description="ε", **slider)
        self.decay_dropdown = widgets.Dropdown(options=DECAYS,
                                               value=s.decay, description="ε decay")
        self.decay_rate_slider = widgets.FloatLogSlider(value=s.decay_rate, base=10, min=-4, max=-0.5,
                                                        step=0.1, description="decay rate",
                                                        readout_format=".4f", **slider)
        self.decay_steps_slider = widgets.IntSlider(value=s.decay_steps, min=10, max=10_000, step=10,
                                                    description="decay steps", **slider)
        self.sigma_slider = widgets.FloatLogSlider(value=s.sigma, base=10, min=-1, max=2, step=0.05,
                                                   description="VDBE σ", readout_format=".2f",
                                                   tooltip="how large a change of Q counts as still "
                                                           "learning (ticks)", **slider)
        self.temperature_slider = widgets.FloatLogSlider(value=temperature, base=10, min=-2, max=2,
                                                         step=0.05, description="temperature",
                                                         readout_format=".2f", **slider)
        self.evaluate_button = widgets.Button(
            description="Evaluate greedily", icon="check", layout=widgets.Layout(width="170px"),
            tooltip="Greedy policy and learning off: how good is what was learned?")
        # Algorithm
        self.algorithm_dropdown = widgets.Dropdown(options=ALGORITHMS, value=algorithm,
                                                   description="algorithm")
        self.alpha_slider = widgets.FloatSlider(value=alpha, min=RANGES["alpha"][0], max=1, step=0.01,
                                                description="α", **slider)
        gammas = sorted(set(GAMMAS) | {float(gamma)})
        self.gamma_slider = widgets.SelectionSlider(options=[(f"{g:g}", g) for g in gammas],
                                                    value=float(gamma), description="γ", **slider)
        self.lambda_slider = widgets.FloatSlider(value=lam, min=0, max=1, step=0.01,
                                                 description="λ", **slider)
        self.initial_field = widgets.FloatText(value=initial, description="initial Q",
                                               tooltip="every Q-value's start (high: optimistic)",
                                               style={"description_width": "90px"},
                                               layout=widgets.Layout(width="200px"))
        # Human trainer
        self.move_buttons = {a: widgets.Button(description=f"{a.name.capitalize()} {arrow}",
                                               layout=widgets.Layout(width="90px"))
                             for a, arrow in zip(Action, "↑↓←→")}
        self.greedy_button = widgets.Button(description="Greedy", layout=widgets.Layout(width="90px"))
        self.keys_hint = widgets.HTML('<span style="color:#616161">or point the mouse at the robot and '
                                      'press ← ↑ → ↓ or W A S D (G: greedy)</span>')
        self.record_toggle = widgets.ToggleButton(description="Record", icon="circle",
                                                  tooltip="record the moves as a demonstration")
        self.replay_button = widgets.Button(description="Replay into learner", icon="repeat",
                                            layout=widgets.Layout(width="180px"))
        self.demo_label = widgets.HTML("no demonstration recorded")
        # Environment
        self.environment_buttons = widgets.ToggleButtons(options=KINDS, value=SIMULATION)
        self.surface_buttons = widgets.ToggleButtons(
            options=GROUNDS, value=self.environments.surface, description="surface",
            tooltips=("the usual ground", "grass: less grip, the best gait changes"),
            style={"button_width": "70px"})
        self.port_dropdown = widgets.Combobox(options=tuple(serial_ports()), description="port",
                                              placeholder="/dev/ttyUSB0 or COM3", ensure_option=False)
        self.refresh_ports_button = widgets.Button(description="", icon="refresh",
                                                   tooltip="list the ports again",
                                                   layout=widgets.Layout(width="40px"))
        self.baud_dropdown = widgets.Dropdown(options=BAUDRATES, value=19200, description="baud")
        self.connect_button = widgets.Button(description="Connect", icon="plug")
        self.disconnect_button = widgets.Button(description="Disconnect", icon="power-off")
        self.environment_status = widgets.HTML()
        # Files
        self.q_path_field = widgets.Text(value="q_table.npz", description="Q-table file",
                                         style={"description_width": "90px"})
        self.save_q_button = widgets.Button(description="Save Q", icon="save")
        self.load_q_button = widgets.Button(description="Load Q", icon="folder-open")
        self.fit_button = widgets.Button(
            description="Fit simulator", icon="magic", layout=widgets.Layout(width="150px"),
            tooltip="fit the simulator's physics to the rewards measured on the robot; the result "
                    "is offered in the Environment tab as 'Fitted simulation'")
        self.fit_status = widgets.HTML("measure on a robot (Environment tab), then fit the simulator to it")
        # Views
        self.robot_view = widgets.HTML()
        self.key_area = KeyArea([self.robot_view], self._on_key)
        self.reward_plot = widgets.HTML()
        self.gait_view = widgets.HTML()

        self.serial_row = widgets.HBox([self.port_dropdown, self.refresh_ports_button, self.baud_dropdown])

        self._wire()
        in_row = (self.epsilon_slider, self.alpha_slider, self.gamma_slider) if compact else ()

        def box(children):
            return widgets.VBox([child for child in children if child is not None and child not in in_row])

        tabs = widgets.Tab(children=[
            box([self.policy_dropdown, self.epsilon_slider, self.decay_dropdown,
                 self.decay_rate_slider, self.decay_steps_slider, self.temperature_slider, self.sigma_slider,
                 self.evaluate_button]),
            box([self.algorithm_dropdown, self.alpha_slider, self.gamma_slider, self.lambda_slider,
                 self.initial_field, self.episode_steps if compact else None]),
            widgets.VBox([widgets.HBox([widgets.HTML(layout=widgets.Layout(width="94px")),
                                        self.move_buttons[Action.UP]]),
                          widgets.HBox([self.move_buttons[Action.LEFT], self.greedy_button,
                                        self.move_buttons[Action.RIGHT]]),
                          widgets.HBox([widgets.HTML(layout=widgets.Layout(width="94px")),
                                        self.move_buttons[Action.DOWN]]),
                          self.keys_hint,
                          widgets.HBox([self.record_toggle, self.replay_button, self.demo_label])]),
            widgets.VBox([self.environment_buttons, self.surface_buttons,
                          self.serial_row,
                          widgets.HBox([self.connect_button, self.disconnect_button]),
                          self.environment_status]),
            widgets.VBox([self.q_path_field, widgets.HBox([self.save_q_button, self.load_q_button]),
                          self.fit_button, self.fit_status]),
        ])
        for i, title in enumerate(TABS):
            tabs.set_title(i, title)
        self.tabs = tabs
        controls = widgets.HBox([self.start_button, self.pause_button, self.step_button, self.reset_button,
                                 self.learning_toggle])
        if compact:
            # One short row of sliders; the robot beside the reward curve and the gait bars;
            # the tabs and the live reward table folded away underneath.
            wrap = dict(flex_flow="row wrap")  # on a narrow page the second half goes below
            sliders = widgets.HBox([self.speed_slider, self.epsilon_slider, self.alpha_slider,
                                    self.gamma_slider], layout=widgets.Layout(**wrap))
            column = f"{self._size['width'] * scale + 4:.0f}px"  # the drawings' width: texts wrap in it
            self.key_area.widget.layout = widgets.Layout(width=column)
            pictures = widgets.HBox([self.key_area.widget,
                                     widgets.VBox([self.reward_plot, self.gait_view, self.hint],
                                                  layout=widgets.Layout(width=column))],
                                    layout=widgets.Layout(**wrap))
            controls.layout = widgets.Layout(**wrap)
            for button in controls.children:
                wide = 130 if button is self.learning_toggle else 96
                button.layout = widgets.Layout(width=f"{wide * scale:.0f}px")
            for widget in (self.epsilon_slider, self.alpha_slider, self.gamma_slider):
                widget.style.description_width = f"{16 * scale:.0f}px"  # one letter: more track
            self.speed_slider.style.description_width = f"{52 * scale:.0f}px"
            self.more = widgets.Accordion(children=[widgets.VBox([tabs, self.editor.widget])],
                                          selected_index=None)
            self.more.set_title(0, "more settings, and the reward table")
            self.more.add_class("cl-more")
            parts = [controls, sliders, self.counter, self.status, pictures, self.more]
        else:
            self.more = None
            settings = widgets.VBox([widgets.HBox([self.speed_slider, self.episode_steps]), self.hint])
            pictures = widgets.HBox([widgets.VBox([self.key_area.widget, self.reward_plot, self.gait_view]),
                                     self.editor.widget])
            parts = [controls, settings, self.counter, self.status, tabs, pictures]
        style = _font_style(self.font_scale)
        self.widget = widgets.VBox(([widgets.HTML(style)] if style else []) + parts)
        if style:
            self.widget.add_class(_font_class(self.font_scale))
        self.widget.add_class(f"cl-layout-{self.layout}")
        self._add_classes()
        self._update_enabled()

    def _add_classes(self) -> None:
        """Stable CSS classes (``cl-…``) for browser tests and custom styles; the visible texts may change."""
        named = {"cl-dashboard": self.widget, "cl-counter": self.counter, "cl-status": self.status,
                 "cl-hint": self.hint, "cl-tabs": self.tabs, "cl-robot": self.robot_view,
                 "cl-reward-plot": self.reward_plot, "cl-gait-bars": self.gait_view,
                 "cl-start": self.start_button, "cl-pause": self.pause_button,
                 "cl-step": self.step_button, "cl-reset": self.reset_button,
                 "cl-learning": self.learning_toggle, "cl-speed": self.speed_slider,
                 "cl-episode-steps": self.episode_steps, "cl-policy": self.policy_dropdown,
                 "cl-epsilon": self.epsilon_slider, "cl-temperature": self.temperature_slider,
                 "cl-vdbe-sigma": self.sigma_slider,
                 "cl-evaluate": self.evaluate_button, "cl-algorithm": self.algorithm_dropdown,
                 "cl-alpha": self.alpha_slider, "cl-gamma": self.gamma_slider,
                 "cl-lambda": self.lambda_slider, "cl-initial": self.initial_field,
                 "cl-move-greedy": self.greedy_button,
                 "cl-record": self.record_toggle, "cl-replay": self.replay_button,
                 "cl-environment": self.environment_buttons, "cl-port": self.port_dropdown,
                 "cl-baud": self.baud_dropdown, "cl-connect": self.connect_button,
                 "cl-disconnect": self.disconnect_button, "cl-environment-status": self.environment_status,
                 "cl-surface": self.surface_buttons, "cl-serial-settings": self.serial_row,
                 "cl-q-file": self.q_path_field, "cl-save-q": self.save_q_button,
                 "cl-load-q": self.load_q_button, "cl-fit-sim": self.fit_button,
                 "cl-fit-status": self.fit_status}
        named.update({f"cl-move-{action.name.lower()}": button
                      for action, button in self.move_buttons.items()})
        for name, widget in named.items():
            widget.add_class(name)


    def _wire(self) -> None:
        """Link the setting widgets to the session and connect the buttons (each one line)."""
        for widget_name, setting in LINKED.items():
            self._link(getattr(self, widget_name), setting)
        self.start_button.on_click(lambda _: self.start())
        self.pause_button.on_click(lambda _: self.pause())
        self.step_button.on_click(lambda _: self._guard(self.step))
        self.reset_button.on_click(lambda _: self.reset())
        self.speed_slider.observe(lambda c: setattr(self.runner, "speed", c["new"] or None), "value")
        self.evaluate_button.on_click(lambda _: self.evaluate_greedily())
        for action, button in self.move_buttons.items():
            button.on_click(lambda _, a=action: self._guard(self.push, a))
        self.greedy_button.on_click(lambda _: self._guard(self.push, "greedy"))
        self.record_toggle.observe(lambda c: None if self._syncing else self.record(c["new"]), "value")
        self.replay_button.on_click(lambda _: self._guard(self.replay_demonstration))
        self.environment_buttons.observe(self._on_environment_button, "value")
        self.surface_buttons.observe(
            lambda c: None if self._syncing else self._guard(self.set_surface, c["new"]), "value")
        self.refresh_ports_button.on_click(lambda _: self.refresh_ports())
        self.connect_button.on_click(
            lambda _: self._guard(self.use_environment, SERIAL, port=self.port_dropdown.value,
                                  baudrate=self.baud_dropdown.value))
        self.disconnect_button.on_click(lambda _: self._guard(self.use_environment, SIMULATION))
        self.save_q_button.on_click(lambda _: self._guard(self.save_q, self.q_path_field.value))
        self.load_q_button.on_click(lambda _: self._guard(self.load_q, self.q_path_field.value))
        self.fit_button.on_click(lambda _: self._guard(self.fit_simulator, wait=False))

    def _link(self, widget, setting: str) -> None:
        """A widget shows a session setting and sets it (the session is the source of truth);
        a value the session refuses shows in the status line and the widget goes back."""

        def to_session(change) -> None:
            if self._syncing:
                return
            try:
                setattr(self.session, setting, change["new"])
            except Exception as error:  # noqa: BLE001 - every error a student causes must be visible
                self._show_error(error)
                self._sync(widget, getattr(self.session, setting))

        def from_session(change) -> None:
            if isinstance(widget, widgets.SelectionSlider):
                self._syncing = True  # new stops move the slider: not a change of the setting
                try:
                    _offer(widget, change["new"])  # e.g. a γ between the slider's stops
                finally:
                    self._syncing = False
            self._sync(widget, change["new"])

        widget.observe(to_session, "value")
        self.session.observe(from_session, setting)

    def _on_session(self, change) -> None:
        """The session changed a setting or had an event: update what depends on it."""
        name = change["name"]
        if name == "message":
            self._say(change["new"])
        elif name in ("reset", "environment"):
            with self.lock:
                if name == "environment":
                    self._poses = PoseDrawer(change["new"].rows, change["new"].cols)
                self._last_transition = None
                self._fresh = True
                self._rate = (time.monotonic(), 0, None)
                self._poses.begin_episode()
                self.editor.clear_live()  # a new start, or a new body: its reward table starts empty
        elif name == "recording":
            self._sync(self.record_toggle, change["new"])
            self._show_demonstration()
        elif name == "learning":
            self.learning_toggle.description = "Learning on" if change["new"] else "Learning off"
            self.learning_toggle.button_style = "" if change["new"] else "danger"
        if name in ("policy", "algorithm", "learning", "initial", "reset", "environment", "surface"):
            self._update_enabled()
            self.redraw()

    def _update_enabled(self) -> None:
        """Grey out the sliders that do nothing with the current policy and algorithm."""
        policy, algorithm = self.session.policy, self.session.algorithm
        epsilon_widgets = (self.epsilon_slider, self.decay_dropdown, self.decay_rate_slider,
                           self.decay_steps_slider)
        for widget in epsilon_widgets:
            widget.disabled = policy != "ε-greedy"
        self.temperature_slider.disabled = policy != "Softmax"
        self.sigma_slider.disabled = policy != "VDBE"
        self.alpha_slider.disabled = algorithm == MODEL_BASED
        self.lambda_slider.disabled = algorithm not in WITH_LAMBDA
        serial = self.environment_buttons.value == SERIAL
        # port and baud rate only for the serial robot; Connect only when there is one to connect
        self.serial_row.layout.display = None if serial else "none"
        self.connect_button.layout.display = None if serial else "none"
        self.disconnect_button.disabled = not self.environments.connected
        self.surface_buttons.disabled = not self.environments.can_switch_surface()

    def _repr_mimebundle_(self, **kwargs):
        bundle = self.widget._repr_mimebundle_(**kwargs)
        bundle["text/plain"] = repr(self)
        return bundle

    def __repr__(self) -> str:
        return (f"LearningDashboard({self.environments.kind}, {self.session.algorithm}, "
                f"{self.session.policy}, {self.experiment.total_steps} steps)")

    # --- messages ---------------------------------------------------------------------------

    def _guard(self, method, *args, **kwargs):
        """Call a method for a widget: a mistake shows in the status line, not as a traceback."""
        try:
            return method(*args, **kwargs)
        except Exception as error:  # noqa: BLE001 - every error a student causes must be visible
            self._show_error(error)
            return None

    def _show_error(self, error: BaseException) -> None:
        self._message = draw.error_html(f"{type(error).__name__}: {error}")
        self._refresh_status()

    def _say(self, message: str) -> None:
        self._message = draw.escape(message)
        self._refresh_status()

    def _on_runner_state(self, state: str) -> None:
        self._refresh_status()

    def state_text(self) -> str:
        """What is happening now, in words (the status line's first part)."""
        runner = getattr(self, "runner", None)
        state = runner.state if runner is not None else "paused"
        if state == "stopping":
            return "stopping … (the last step is still running)"
        if state == "stopped":
            return "stopped (this dashboard is closed)"
        if state == "pausing":
            return "pausing … (the last step is still running)"
        policy, steps = self.agent.policy, self.experiment.total_steps
        where = self.environments.kind.lower()
        if self.session.waiting:
            return f"waiting for your move (step {steps})"
        if not self.learning:
            doing = ("evaluating greedily (learning off)" if isinstance(policy, Greedy)
                     else f"acting {self.session.policy}, learning off")
        else:
            doing = f"learning ({self.session.policy}, {self.session.algorithm})"
        if state == "running":
            return f"{doing} in the {where} …"
        if steps == 0:
            return f"ready: press Start, or Step for one step · {doing}"
        return f"paused at step {steps} · {doing}"

    def _refresh_status(self) -> None:
        state = f"<b>{draw.escape(self.state_text())}</b>"
        self.status.value = state + (f" — {self._message}" if self._message else "")

    # --- running ----------------------------------------------------------------------------

    def start(self) -> None:
        """Learn in the background until Pause (the sliders act while it runs)."""
        if self._closed:
            raise RuntimeError("this dashboard was closed; make a new one")
        self._message = ""
        self._rate = (time.monotonic(), self.experiment.total_steps, None)
        self.runner.start()

    def pause(self) -> None:
        """Stop after the current step (what was learned stays)."""
        self.runner.pause()
        self.redraw()

    @property
    def running(self) -> bool:
        return self.runner.running

    def step(self):
        """Pause, take exactly one step and redraw; returns the step's record (``None`` if none)."""
        if not self.runner.pause(timeout=1.0):
            self._say("the last step is still running: try again in a moment")
            return None
        self._message = ""
        record = self._step_once()
        self.redraw()
        return record

    def run(self, steps: int) -> int:
        """Take ``steps`` steps now, in this thread, then redraw; returns the steps taken.

        For notebooks executed without a browser (and tests): bounded, and an
        error is raised after it is shown in the status line. Stops early when
        the human trainer has no move queued.
        """
        self.runner.pause()
        self._message = ""  # the last event's line is old news once a run begins
        taken = 0
        try:
            for _ in range(int(steps)):
                if self._step_once() is None:
                    break
                taken += 1
                if self.runner.throttle.ready():
                    self.redraw()
        except Exception as error:
            self._show_error(error)
            raise
        finally:
            self.redraw()
        return taken

    def _step_once(self):
        """One step of the session; ``None`` (after a short wait) when the human trainer waits."""
        record = self.session.step()
        if record is None:
            time.sleep(0.02)  # the runner asks again soon: no busy loop while nobody moves
        return record

    def _on_step(self, experiment, record) -> None:
        """Step observer (runs inside the step, under the lock): feed the views."""
        transition = record.transition
        self._fresh = False
        if record.step == 1:
            self._poses.begin_episode()
        self._poses.advance(0.0 if transition.info.get("invalid_action") else transition.reward)
        self.editor.record(transition, redraw=False)
        self._last_transition = transition

    def reset(self) -> None:
        """Pause and forget everything learned: Q back to its initial value, a fresh episode."""
        self.runner.pause()
        self.session.reset()
        self._say("reset: everything learned is forgotten")
        self.redraw()

    def close(self) -> None:
        """Stop the runner, disconnect any robot and close the widgets."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        self.runner.stop()
        try:
            self.session.close()
        finally:
            self.widget.close()

    # --- policy and algorithm ---------------------------------------------------------------

    @property
    def policy(self):
        return self.agent.policy

    def set_policy(self, name: str) -> None:
        """Act with another policy (``session.policy = name``; its parameters are the session's)."""
        self.session.policy = name

    def set_algorithm(self, name: str) -> None:
        """Learn with another algorithm from now on (the Q-table stays)."""
        self.session.algorithm = name

    def set_initial(self, value: float) -> None:
        """The Q-table's initial value: used at once if nothing was learned yet, else after Reset."""
        self.session.initial = value

    def set_learning(self, on: bool) -> None:
        """Learning on: the learner watches every step; off: the agent only acts."""
        self.session.learning = bool(on)
        self.redraw()

    @property
    def learning(self) -> bool:
        return self.session.learning

    def evaluate_greedily(self) -> None:
        """Greedy policy and learning off: what has the robot learned? (Then switch learning on again.)"""
        self.session.evaluate_greedily()
        self._say("press Start to watch what was learned; switch learning on again afterwards")

    def _sync(self, widget, value) -> None:
        """Show a value in a widget without calling its callback again."""
        if widget.value != value:
            self._syncing = True
            try:
                widget.value = value
            finally:
                self._syncing = False

    # --- human trainer ----------------------------------------------------------------------

    def push(self, action) -> None:
        """Queue a move for the human trainer (switching to it) and, when paused, take it now."""
        self.session.push(action)
        if not self.runner.running:
            self.step()

    def _on_key(self, action) -> None:
        """A key pressed over the key area (the robot): a move for the human trainer."""
        self._guard(self.push, action)

    def record(self, on: bool = True) -> None:
        """Start (or stop) recording a demonstration: every step from now on is kept."""
        self.session.record(bool(on))

    def replay_demonstration(self) -> int:
        """Let the learner learn from the recorded demonstration again; returns its length."""
        count = self.session.replay()
        self._say(f"replayed {count} demonstrated steps into the {self.session.algorithm} learner")
        self.redraw()
        return count

    def _show_demonstration(self) -> None:
        length = 0 if self.demonstration is None else len(self.demonstration)
        state = "recording · " if self.session.recording else ""
        self.demo_label.value = f"{state}demonstration: {length} steps"

    # --- environments and files -------------------------------------------------------------

    def _on_environment_button(self, change) -> None:
        if self._syncing:
            return
        if change["new"] == SERIAL:  # wait for Connect
            self.refresh_ports()
            self.environment_status.value = "choose the port and the baud rate, then press Connect"
            self._update_enabled()
            return
        self._guard(self.use_environment, change["new"])

    def refresh_ports(self) -> list[str]:
        ports = serial_ports()
        self.port_dropdown.options = tuple(ports)
        if ports and not self.port_dropdown.value:
            self.port_dropdown.value = ports[0]
        return ports

    def use_environment(self, kind: str, *, port: str | None = None, baudrate: int = 19200):
        """Switch to Simulation, Virtual robot or Serial robot, keeping the Q-table.

        The run pauses (press Start to go on). Robot errors show in the status lines.
        """
        self.runner.pause()
        self.environment_status.value = f"switching to {draw.escape(kind)} …"
        try:
            env = self.session.use_environment(kind, port=port, baudrate=baudrate)
        except Exception as error:
            self.environment_status.value = draw.error_html(error)
            self._sync(self.environment_buttons, self.environments.kind)
            self._update_enabled()
            self.redraw()
            raise
        self._sync(self.environment_buttons, self.environments.kind)
        self._sync(self.surface_buttons, self.environments.surface)
        self.environment_status.value = draw.escape(self._where_text(baudrate))
        self._say(f"{self.environments.kind}: the Q-table is kept. Press Start "
                  f"(Evaluate greedily first to see what was learned).")
        self._update_enabled()
        self.redraw()
        return env

    def _where_text(self, baudrate: int) -> str:
        kind, place = self.environments.kind, self.environments.place
        if kind == VIRTUAL:
            return f"now in the virtual robot on {place}"
        if kind == SERIAL:
            return f"now in the serial robot on {place} at {baudrate} baud"
        if kind == FITTED:
            return "now in the simulation fitted to the robot"
        return f"now in the simulation: {self.env!r}"

    def set_surface(self, surface: str) -> None:
        """Put the simulated or the virtual robot on ``"tar"`` or ``"grass"`` (learning goes on)."""
        self.session.set_surface(surface)
        self._sync(self.surface_buttons, surface)
        self._say(f"the {self.environments.kind.lower()} is on {surface} now: its best gait changes, "
                  f"learning goes on")
        self.redraw()

    @property
    def env(self):
        return self.session.env

    # --- fitting the simulator to the robot -------------------------------------------------

    def robot_measurements(self):
        """``(table, counts)`` measured on the robot in use (or the last one used); see
        :meth:`LearningSession.robot_measurements`."""
        return self.session.robot_measurements()

    def fit_simulator(self, *, wait: bool = True, seed: int | None = None):
        """Fit the simulator to the robot's measured table (``cl.fit_crawler``), and offer it in
        the Environment tab as "Fitted simulation".

        Args:
            wait: fit in this thread and return the result (notebooks, tests); ``False``
                fits in the background (the button: a fit takes a while) and returns ``None``.
            seed: the search's seed (default: the dashboard's seed, or 0).

        Returns:
            The :class:`~crawlerlib.worlds.fitting.FitResult` (with ``wait``).
        """
        tried = int((self.session.fit_data()[1] > 0).sum())
        self.fit_status.value = draw.escape(f"fitting the simulator to {tried} measured moves … "
                                            "(this can take a minute)")
        self.fit_button.disabled = True

        def fit():
            try:
                result = self.session.fit_simulator(seed=seed)
                self._offer_fit(result)
                return result
            except Exception as error:
                self.fit_status.value = draw.error_html(f"{type(error).__name__}: {error}")
                raise
            finally:
                self.fit_button.disabled = False

        if wait:
            return fit()
        threading.Thread(target=lambda: self._guard(fit), name="crawlerlib-fit", daemon=True).start()
        return None

    def _offer_fit(self, result) -> None:
        """Make a fit's simulator (already kept by the session) a choice of the Environment tab."""
        options = KINDS + (FITTED,)
        if tuple(self.environment_buttons.options) != options:
            current = self.environment_buttons.value
            self._syncing = True
            try:
                self.environment_buttons.options = options
                self.environment_buttons.value = current
            finally:
                self._syncing = False
        summary = getattr(result, "_repr_html_", None)
        self.fit_status.value = (summary() if summary is not None else draw.escape(str(result))) + (
            "<br>Choose <b>Fitted simulation</b> in the Environment tab to learn in it.")
        self._say("the simulator is fitted to the robot: 'Fitted simulation' in the Environment tab")


    def save_q(self, path) -> None:
        """Save the Q-table (``.npz``)."""
        written = self.session.save(path)
        self._say(f"Q-table saved to {written}")

    def load_q(self, path) -> None:
        """Load a Q-table into this one (same grid size); learning goes on from it."""
        self.session.load(path)
        self._say(f"Q-table loaded from {path}")
        self.redraw()

    # --- drawing ----------------------------------------------------------------------------

    def redraw(self) -> None:
        """Draw every picture from the current state (the runner calls this ≤ 20 times a second)."""
        with self.lock:
            env, transition, fresh = self.env, self._last_transition, self._fresh
            poses = self._poses.resting(env) if fresh else self._poses.poses(env, transition)
            tick = self._poses.tick_length(env)
            world = self.environments.model_world()
            learned = greedy_cycle(self.Q, world, start=env.state) if world is not None else None
            best = self._best(world) if world is not None else None
            measured = best is not None and _measured(best, env)
            rewards, steps = list(self.rewards), self.experiment.total_steps
            self.editor.model = world  # gaits on the live table are measured in the model
            editor_frame = self.editor.frame()
            counter = self._counter_text()
            here = _next_cell(env, fresh)
            possible = [bool(env.valid[here, a]) for a in Action]
        speed = self.runner.speed
        duration = 0.0 if speed is None or speed > 10 else min(0.6, 0.8 / speed)
        if poses:
            self.robot_view.value = draw.robot(poses, duration=duration, zoom=self.font_scale,
                                              note=_move_note(transition, fresh, tick), **self._size)
        self.reward_plot.value = draw.reward_plot(rewards, steps=steps, zoom=self.font_scale,
                                                 width=self._size["width"], height=self._plot_height)
        self._draw_gaits(learned, best, measured)
        self.editor.picture.value = editor_frame
        self.counter.value = counter
        for action, button in self.move_buttons.items():
            button.disabled = not possible[action]
            button.tooltip = "" if possible[action] else "not possible from here (a border or a wall)"
        self._refresh_status()
        if self.session.recording or self.demonstration is not None:
            self._show_demonstration()

    def _draw_gaits(self, learned, best, measured: bool) -> None:
        """The gait bars and the stuck hint, only where they mean something."""
        show = self.learning and best is not None
        if show and not measured:
            self.gait_view.value = ('<span class="cl-not-measured" style="color:#616161">'
                                    'best: not measured yet (the robot has not tried every move of a '
                                    'gait)</span>')
        elif show:
            self.gait_view.value = draw.gait_bars(learned, best, zoom=self.font_scale,
                                                 width=self._size["width"])
        self.gait_view.layout.visibility = "visible" if show else "hidden"
        self.hint.layout.visibility = "visible" if show and measured else "hidden"

    def _counter_text(self) -> str:
        experiment = self.experiment
        now = time.monotonic()
        then, steps_then, rate = self._rate
        running = self.runner.state == "running"
        if running and now - then >= 1.0:
            rate = max(0.0, (experiment.total_steps - steps_then) / (now - then))
            self._rate = (now, experiment.total_steps, rate)
        policy = self.agent.policy
        speed = f" · {rate:.0f} steps/s" if running and rate is not None else ""
        reported = contracts.loggable_parameters(policy)  # what the policy itself says it has
        epsilon = f" · ε now {reported['epsilon']:.3f}" if "epsilon" in reported else ""
        if "temperature" in reported:
            epsilon += f" · temperature {reported['temperature']:.2f}"
        if policy is self.policies["VDBE"]:
            epsilon = (f" · ε here {policy.epsilon_of(self.env.state):.2f}, "
                       f"mean {float(policy.epsilons.mean()):.2f}")
        waiting = (f" · {policy.waiting} moves queued" if isinstance(policy, HumanTrainer) else "")
        return (f"<b>step {experiment.total_steps}</b> · episode {experiment.episode + 1}, "
                f"step {experiment.step_in_episode}{speed}{epsilon}{waiting}")



def _next_cell(env, fresh: bool) -> int:
    """The cell the next move starts from: the start cell before an episode's first step
    (a robot: where it is, it cannot be moved there), else where the robot is."""
    if fresh and not hasattr(env, "observed_gridworld"):
        return env.state_index(env.start)
    return int(env.state)


def _move_note(transition, fresh: bool, tick: float) -> str:
    """The line under the distance: the last move's reward in encoder ticks and in cm."""
    if fresh or transition is None:
        return "at the start: no move yet"
    name = Action(transition.action).name
    if transition.info.get("invalid_action"):
        return f"last move {name}: not possible from there"
    reward = float(transition.reward)
    return f"last move {name}: {draw.number(reward)} ticks = {reward * tick:+.2f} cm"


def _measured(gait, env) -> bool:
    """Whether a robot has tried every move of ``gait`` (a simulation knows all its moves)."""
    counts = getattr(env, "move_counts", None)
    if counts is None:
        return True
    counts = np.asarray(counts).reshape(env.rows * env.cols, len(Action))
    cells = [parse_cell(label, env.rows, env.cols) for label in gait.cells]
    if not cells:
        return False
    for (r1, c1), (r2, c2) in zip(cells, cells[1:] + cells[:1]):
        move = {(-1, 0): Action.UP, (1, 0): Action.DOWN, (0, -1): Action.LEFT,
                (0, 1): Action.RIGHT}.get((r2 - r1, c2 - c1))
        if move is None or counts[r1 * env.cols + c1, move] == 0:
            return False
    return True




def _font_class(scale: float) -> str:
    return f"cl-font-{round(scale * 100)}"


def _font_style(scale: float) -> str:
    """A style sheet that scales the widgets' text (ipywidgets' own size variables) inside the
    dashboard by ``scale``; ``""`` at 1. The drawings are scaled with their ``zoom``."""
    if scale == 1.0:
        return ""
    sizes = {"--jp-widgets-font-size": 13, "--jp-widgets-inline-height": 28,
             "--jp-widgets-inline-width": 300, "--jp-widgets-inline-width-short": 148,
             "--jp-widgets-inline-label-width": 80, "--jp-widgets-inline-margin": 4,
             "--jp-ui-font-size1": 13, "--jp-content-font-size1": 14}
    rules = ";".join(f"{name}:{size * scale:.0f}px" for name, size in sizes.items())
    return (f"<style>.{_font_class(scale)}{{{rules};font-size:{13 * scale:.0f}px}}"
            f".{_font_class(scale)} .widget-html-content{{font-size:{13 * scale:.0f}px}}</style>")


def _offer(slider, value: float) -> None:
    """Add ``value`` to a selection slider's stops if it is not one of them."""
    values = [v for _, v in slider.options]
    if value not in values:
        slider.options = [(f"{v:g}", v) for v in sorted(set(values) | {value})]


def _nearest_speed(speed: float | None) -> int:
    """The speed slider's option closest to ``speed`` (0: as fast as possible)."""
    if not speed:
        return 0
    return min((value for _, value in SPEEDS if value), key=lambda value: abs(value - speed))


