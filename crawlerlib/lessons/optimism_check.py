"""Lesson 04's optimistic initial values: which starting value makes 300 actions enough?

The robot learns on the recorded robot with sensor noise (σ = 1.5 ticks) for the
lab's 300 actions — about 30 seconds with a move time of 0.1 s — with the lab's
settings (:data:`crawlerlib.LAB_SETTINGS`: Q-learning, α = 1, γ = 0.95 and no
random moves at all, ε = 0) except the starting value: it explores only because
untried moves start with a value that looks better than what it has found. The
check runs the student's starting value over 200 seeds and compares it with
other values run the same way.
"""

from __future__ import annotations

import numpy as np

from crawlerlib.learning.settings import LAB_SETTINGS
from crawlerlib.lessons.checks import FAIL, TODO, _is_stub_value, _number, _Outcome, _report, _wrong

#: The learner of the experiment: the lab's settings without its starting value.
SETTINGS = {k: LAB_SETTINGS[k] for k in ("alpha", "gamma", "epsilon")}
STEPS, NOISE, SEEDS = 300, 1.5, 200
#: The starting values the student's is compared with.
INITIALS = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 100.0, 120.0, 150.0, 200.0, 500.0)
#: To pass: this share of runs walks forward at the end, and the mean gait is within
#: this share of the best starting value's.
FORWARD, NEAR_BEST = 0.85, 0.85


def optimism_experiment(initial, *, seeds: int = SEEDS):
    """A :func:`crawlerlib.batch_run` of the experiment for one or several starting values."""
    from crawlerlib.learning.batch import batch_run
    from crawlerlib.worlds.recorded import recorded_robot

    world = recorded_robot(noise=NOISE)
    return batch_run(world, LAB_SETTINGS["algorithm"], seeds=seeds, steps=STEPS, initial=initial, **SETTINGS)


def optimism_table(result) -> dict[float, tuple[float, float]]:
    """``{initial: (share of runs walking forward, mean reward per step of the final gaits)}``."""
    table = {}
    for value in np.unique(result.param("initial")):
        gaits = np.array([g.reward_per_step for g in result.select(initial=value).greedy_gaits()])
        table[float(value)] = (float(np.mean(gaits > 1e-9)), float(gaits.mean()))
    return table


def check_initial_value(initial) -> bool:
    """Check the student's starting value for 300 actions on the noisy recorded robot.

    Passes when at least :data:`FORWARD` of the runs walk forward after 300 actions
    and their final gaits earn at least :data:`NEAR_BEST` of what the best value of
    :data:`INITIALS` gives. Several values pass; the hints say which way to go.
    """
    name = "initial value"

    def body():
        if _is_stub_value(initial):
            raise _Outcome([f"{TODO} {name}: not done yet — set `my_initial` to a number."])
        value = _number(name, "my_initial", initial)
        if value < 0 or value > 10_000:
            raise _wrong(name, "my_initial", "a starting value from 0 to 10000 ticks", value,
                         "Q-values are in ticks; the crawler's values are tens of ticks.")
        table = optimism_table(optimism_experiment(list(INITIALS)))
        forward, gait = (table[value] if value in table else
                         next(iter(optimism_table(optimism_experiment(value)).values())))
        best = max(g for _, g in table.values())
        lines = [f"with every Q-value starting at {value:g}, {forward:.0%} of {SEEDS} runs walk forward "
                 f"after {STEPS} actions; their gaits earn {gait:.2f} per step on average (the best "
                 f"starting values tried: about {best:.2f})."]
        if forward >= FORWARD and gait >= NEAR_BEST * best:
            return lines
        lower = [g for v, (_, g) in table.items() if v < value]
        higher = [g for v, (_, g) in table.items() if v > value]
        if higher and max(higher) > gait and (not lower or max(higher) >= max(lower)):
            hint = ("start higher: with low starting values a move the robot has not tried looks no "
                    "better than one it knows, so the greedy robot settles in the first gait that pays. "
                    "A starting value Q₀ keeps it trying new moves until it finds moves worth about "
                    "(1 − γ)·Q₀ per step (lesson 02: V ≈ ρ / (1 − γ)).")
        else:
            hint = ("start lower: far above the true values, every move looks good, and each one must "
                    "be tried again and again before its value has come down — 300 actions are used up "
                    "trying, not walking.")
        raise _Outcome([f"{FAIL} {name}: {STEPS} actions are not enough with this starting value."]
                       + [f"  {x}" for x in lines] + [f"  hint: {hint}"])

    return _report(name, body, "04", design=True)
