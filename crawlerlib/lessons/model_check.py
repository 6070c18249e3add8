"""Lesson 01's check: a reward model is judged by the gait it plans, walked on the robot.

A model passes when the best gait planned on it earns at least 90 % of the
robot's best gait when the robot walks it, and it makes none of the classic
mistakes of the exercise. Each mistake is recognised from the signs of the
model's rewards, compared with the robot's table move by move:

- **signs flipped**: forward and backward exchanged everywhere;
- **left and right swapped**: folding the forearm back (RIGHT) is the stroke
  that pulls the body forward, not stretching it (LEFT);
- **strokes only**: pressing the tip down and lifting it off move the body too;
- **touch-down missing**: moving the arm DOWN onto the ground pushes the body;
- **lift rewarded**: lifting the tip off the ground (UP) lets the body roll back.

It is a design task: many models are right, so the check gives hints and
measurements, never "the" model.
"""

from __future__ import annotations

import numpy as np

from crawlerlib.lessons.checks import FAIL, TODO, TRIES, _is_stub_value, _Outcome, _report, _slug
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import as_gridworld

#: The share of the robot's best gait that the planned gait must earn to pass.
PASS_SHARE = 0.9

_U, _D, _L, _R = int(Action.UP), int(Action.DOWN), int(Action.LEFT), int(Action.RIGHT)

#: Each classic mistake: what it means, in a student's words.
MISTAKES = {
    "signs flipped": "your model rewards what pushes the robot back and punishes what moves it "
                     "forward: almost every sign is the wrong way round. The reward is the distance "
                     "the body moves *forward*.",
    "left and right swapped": "the forward stroke is RIGHT (folding the forearm back while the tip is "
                              "on the ground pulls the body over it); LEFT, stretching the arm along "
                              "the ground, pushes the body back.",
    "strokes only": "your model rewards only LEFT and RIGHT. Pressing the arm DOWN onto the ground and "
                    "lifting it UP off the ground move the body too.",
    "touch-down missing": "moving the arm DOWN until the tip is on the ground (and pressing it in) "
                          "pushes the body forward: your model gives those moves nothing.",
    "lift rewarded": "lifting the tip off the ground (UP from the lower rows) lets the body roll back: "
                     "that costs reward, it does not earn it.",
}


def _signs(table: np.ndarray, tolerance: float) -> np.ndarray:
    return np.where(np.abs(table) <= tolerance, 0, np.sign(table)).astype(int)


def _share(mask: np.ndarray) -> float:
    return float(mask.mean()) if mask.size else 0.0


def diagnose(model, robot, tolerance: float = 2.0) -> list[str]:
    """The names of the classic mistakes (keys of :data:`MISTAKES`) that ``model`` makes.

    Args:
        model: the student's GridWorld.
        robot: the robot's table (a GridWorld, CrawlerSim or recorded robot).
        tolerance: the robot's rewards within this many ticks of 0 count as "nothing"
            (sensor noise); the model's within 0.5 (a student writes 0 for nothing).
    """
    mine = _signs(as_gridworld(model).expected_rewards, 0.5)
    truth = _signs(as_gridworld(robot).expected_rewards, tolerance)
    valid = as_gridworld(robot).valid
    moving = valid & (truth != 0)
    if _share(mine[moving] == -truth[moving]) >= 0.6:
        return ["signs flipped"]
    found = []
    if all(_share(mine[moving[:, a], a] == -truth[moving[:, a], a]) >= 0.6 for a in (_L, _R)):
        found.append("left and right swapped")
    vertical = valid[:, [_U, _D]]
    if not np.any(mine[:, [_U, _D]][vertical]) and np.any(mine[:, [_L, _R]][valid[:, [_L, _R]]]):
        return found + ["strokes only"]
    touch = valid[:, _D] & (truth[:, _D] > 0)
    if _share(mine[touch, _D] <= 0) >= 0.6:
        found.append("touch-down missing")
    lift = valid[:, _U] & (truth[:, _U] < 0)
    if _share(mine[lift, _U] > 0) >= 0.5:
        found.append("lift rewarded")
    return found


def _gait_moves(grid, cells) -> list[tuple[int, int]]:
    """(state, action) of each move of a cycle given by its cell labels."""
    moves = []
    for here, there in zip(cells, cells[1:] + cells[:1]):
        s, t = grid.state_index(here), grid.state_index(there)
        moves.append((s, next(a for a in range(4) if grid.valid[s, a] and grid.successor[s, a] == t)))
    return moves


def check_reward_model(model, robot=None, *, tolerance: float = 2.0) -> bool:
    """Check a student's reward model: plan its best gait, walk that gait on the robot.

    It passes when the planned gait earns at least :data:`PASS_SHARE` of the robot's
    best gait per step and the model makes none of the :data:`MISTAKES`. The first
    wrong try names the mistake; from the second on the feedback also lists what
    each move of the planned gait earned on the robot against what the model promised.

    Args:
        model: the student's GridWorld (5 × 5, the robot's cells).
        robot: the robot's table to walk the gait on (default: the recorded robot of
            the paper, :func:`crawlerlib.recorded_robot`); a GridWorld, CrawlerSim or
            measured table.
        tolerance: the robot's rewards within this many ticks of 0 count as "nothing".

    Returns:
        A :class:`~crawlerlib.lessons.verdicts.Verdict`, true when the model passed.
    """
    from crawlerlib.learning.evaluation import best_gait
    from crawlerlib.lessons.text import cycle_reward
    from crawlerlib.worlds.recorded import recorded_robot

    name = "reward model"
    real = as_gridworld(recorded_robot() if robot is None else robot)
    exercise = f"01.{_slug(name)}"

    def body():
        if _is_stub_value(model):
            raise _Outcome([f"{TODO} {name}: not done yet — build your model: "
                            "my_model = cl.GridWorld(5, 5) and my_model.set_reward(...)."])
        try:
            grid = as_gridworld(model)
        except (TypeError, ValueError):
            grid = None
        if grid is None or (grid.rows, grid.cols) != (real.rows, real.cols):
            raise _Outcome([f"{FAIL} {name}: your model is not a {real.rows} × {real.cols} GridWorld "
                            "(make it with my_model = cl.GridWorld(5, 5))."])
        if not np.any(grid.expected_rewards[real.valid]):
            raise _Outcome([f"{TODO} {name}: not done yet — every reward of your model is 0. "
                            "Set the rewards of the moves that push the robot (set_reward)."])
        planned = best_gait(grid)
        walked = cycle_reward(real, planned.cells)
        best = best_gait(real).reward_per_step
        share = walked / best if best > 0 else 0.0
        lines = [f"the gait your model plans: {' → '.join(planned.cells + planned.cells[:1])} "
                 f"(your model promises {planned.reward_per_step:.2f} per step)",
                 f"walked on the robot it earns {walked:.2f} per step: {share:.0%} of the robot's "
                 f"best gait ({best:.2f}); to pass, at least {PASS_SHARE:.0%}."]
        mistakes = diagnose(grid, real, tolerance)
        if share >= PASS_SHARE - 1e-9 and not mistakes:
            return lines
        tries = TRIES[exercise] + 1
        head = (f"{FAIL} {name}: " + ("; ".join(mistakes) if mistakes else
                                      "its gait is not good enough on the robot") + ".")
        out = [head] + [f"  {x}" for x in lines]
        if share >= PASS_SHARE - 1e-9:
            out.append("  the gait is good, but the model is wrong in a way that will mislead a "
                       "planner on another robot:")
        out += [f"  hint: {MISTAKES[m]}" for m in mistakes]
        if not mistakes:
            out.append("  hint: the signs look right; the sizes decide which gait is planned. "
                       "Which moves of your gait cost the robot more than your model says?")
        if tries >= 2:
            out.append("  what each move of your gait earned (yours / on the robot):")
            for s, a in _gait_moves(real, list(planned.cells)):
                out.append(f"    {real.label(s)} {Action(a).name:<5}: {grid.expected_rewards[s, a]:g} / "
                           f"{real.expected_rewards[s, a]:g}")
        else:
            out.append("  (run the check again after a change: from the second try on it also "
                       "shows what each move of your gait earned on the robot)")
        raise _Outcome(out)

    return _report(name, body, "01", design=True)
