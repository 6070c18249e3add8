"""Lesson 03's design task: choose α and ε for a robot that is moved to a new floor every 1000 steps.

The check runs the student's settings over seeds on tar, grass, tar, grass (1000
steps each, noisy rewards, starting from the values planned for tar) and
compares the reward earned on the way with a grid of other settings run the
same way. It passes within 5 % of the best setting of the grid. It is a design
task: several settings pass, and the check never names one; its hints say in
which direction a better setting lies, and why.
"""

from __future__ import annotations

import numpy as np

from crawlerlib.lessons.checks import FAIL, TODO, _is_stub_value, _number, _Outcome, _report, _wrong

#: The settings the student's choice is compared with.
ALPHAS = (0.1, 0.3, 0.5, 0.7, 0.9)
EPSILONS = (0.0, 0.02, 0.05, 0.1, 0.2)
#: Within this share of the best setting's reward passes.
SHARE = 0.95
#: The discount of the experiment: far-sighted enough that the values planned for tar
#: lead back to the tar gait from every cell of the simulator.
GAMMA = 0.95


def floor_experiment(alpha, epsilon, *, seeds: int = 30, noise: float = 1.5, steps_per_floor: int = 1000):
    """Q-learning runs on tar, grass, tar, grass, starting from the planned tar values.

    Returns a :class:`~crawlerlib.lessons.floors.FloorRuns`, and the frozen tar
    policy's mean reward per step over the same floors (what not learning earns).
    """
    from crawlerlib.learning.evaluation import best_gait
    from crawlerlib.learning.planning import value_iteration
    from crawlerlib.lessons.floors import changing_floors
    from crawlerlib.lessons.text import cycle_reward
    from crawlerlib.worlds.crawler import CrawlerSim

    tar, grass = CrawlerSim(), CrawlerSim(surface="grass")
    planned = value_iteration(tar, gamma=GAMMA)[1]
    gait = best_gait(tar)
    runs = changing_floors([tar, grass, tar, grass], steps_per_floor=steps_per_floor, alpha=alpha,
                           epsilon=epsilon, gamma=GAMMA, noise=noise, seeds=seeds, Q0=planned,
                           start=gait.cells[0])
    frozen = (gait.reward_per_step + cycle_reward(grass, gait.cells)) / 2
    return runs, frozen


def check_floor_settings(alpha, epsilon) -> bool:
    """Check the student's ``alpha`` and ``epsilon`` for a floor that changes every 1000 steps.

    Returns:
        A :class:`~crawlerlib.lessons.verdicts.Verdict`, true within 5 % of the best setting
        of the grid (:data:`ALPHAS` × :data:`EPSILONS`).
    """
    name = "alpha and epsilon for changing floors"

    def body():
        if _is_stub_value(alpha) or _is_stub_value(epsilon):
            raise _Outcome([f"{TODO} {name}: not done yet — set `my_alpha` and `my_epsilon`."])
        a = _number(name, "my_alpha", alpha)
        e = _number(name, "my_epsilon", epsilon)
        if not 0 < a <= 1:
            raise _wrong(name, "my_alpha", "a learning rate in (0, 1]", a,
                         "α = 0 never learns; α = 1 trusts the last reading only.")
        if not 0 <= e <= 1:
            raise _wrong(name, "my_epsilon", "a probability in [0, 1]", e,
                         "ε is the probability of a random move.")
        grid, frozen = floor_experiment(list(ALPHAS), list(EPSILONS))
        table = {(x, y): grid.mean_reward(x, y) for x in ALPHAS for y in EPSILONS}
        on_grid = [k for k in table if np.isclose(k[0], a) and np.isclose(k[1], e)]
        mine = table[on_grid[0]] if on_grid else floor_experiment(a, e)[0].mean_reward()
        best = max(table.values())
        lines = [f"your robot earned {mine:.2f} per step over the 4000 steps (30 seeds); the best "
                 f"settings tried earn about {best:.2f}; a robot that stops learning on tar "
                 f"earns {frozen:.2f}."]
        if mine >= SHARE * best:
            return lines + [f"within {1 - SHARE:.0%} of the best settings tried."]
        near_a = min(ALPHAS, key=lambda x: abs(x - a))
        near_e = min(EPSILONS, key=lambda y: abs(y - e))
        hints = []
        larger = [table[(x, near_e)] for x in ALPHAS if x > near_a + 1e-9]
        smaller = [table[(x, near_e)] for x in ALPHAS if x < near_a - 1e-9]
        if larger and max(larger) > mine + 0.05:
            hints.append("a larger α earns more here: after each change of floor the old values are "
                         "wrong, and a small α takes many steps to unlearn them.")
        elif smaller and max(smaller) > mine + 0.05:
            hints.append("a smaller α earns more here: with noisy readings a large α follows every "
                         "unlucky reward.")
        fewer = [table[(near_a, y)] for y in EPSILONS if y < near_e - 1e-9]
        more = [table[(near_a, y)] for y in EPSILONS if y > near_e + 1e-9]
        if fewer and max(fewer) > mine + 0.05:
            hints.append("less exploring earns more here: every random move costs reward, and a change "
                         "of floor already makes the old gait look worse, so the robot tries others "
                         "without ε's help.")
        elif more and max(more) > mine + 0.05:
            hints.append("more exploring earns more here: without random moves the robot may never try "
                         "the gait that suits the new floor.")
        if not hints:
            hints.append("change one setting at a time and watch what the robot earns.")
        raise _Outcome([f"{FAIL} {name}: your robot earns less than the best settings tried."]
                       + [f"  {x}" for x in lines] + [f"  hint: {h}" for h in hints])

    return _report(name, body, "03", design=True)
