"""Lesson 04's human-trainer experiment, repeated over seeds."""

from __future__ import annotations

from collections.abc import Sequence

from crawlerlib._validate import check_int

DEMONSTRATION = ("DOWN",) * 3 + ("RIGHT", "DOWN", "LEFT", "UP") * 5
"""Lesson 04's demonstration: down to A3, then the stroke A3 → B3 → B4 → A4 → A3 five times."""


def demonstrated(world, seed: int, moves: Sequence[str] = DEMONSTRATION, *, steps: int = 2000,
                 alpha: float = 0.5, gamma: float = 0.9):
    """The greedy gait a robot learns after ``moves`` of a human trainer, then greedily alone.

    Q-learning (from Q = 0) watches the trainer's moves, then the robot goes on with
    ε = 0 until ``steps`` moves in all, as lesson 04's section 7 does.

    Args:
        world: the robot (e.g. ``cl.recorded_robot(noise=1.5)``); it is reset with ``seed``.
        seed: seeds the world and the greedy policy's tie-breaking.
        moves: the trainer's moves ("UP", "DOWN", "LEFT", "RIGHT"); none for a robot alone.
        steps: all moves of the run, the trainer's included (at least ``len(moves)``).
        alpha, gamma: the learner's settings.

    Returns:
        The greedy gait of the learned Q-table (a ``Gait``).
    """
    import crawlerlib as cl

    seed = check_int("seed", seed, 0)
    steps = check_int("steps", steps, max(1, len(moves)))
    Q = cl.QTable(world)
    trainer = cl.HumanTrainer(Q)
    for move in moves:
        trainer.push(move)
    agent = cl.Agent(trainer)
    agent.add_observer(cl.QLearning(Q, alpha=alpha, gamma=gamma))
    experiment = cl.Experiment(agent, world, steps=steps, seed=seed)
    experiment.run(trainer.waiting)
    agent.policy = cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed)
    experiment.run()
    return cl.greedy_cycle(Q, world)
