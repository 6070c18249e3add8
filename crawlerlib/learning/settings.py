"""The settings the lab teaches, in one place: ``cl.LAB_SETTINGS``.

The lessons, the README, the dashboard's and the CLI's defaults read this dict,
so the whole lab changes together. The values are chosen so that tabular
Q-learning walks forward on the paper's robot within about 300 actions (the
paper's "about 30 seconds"), with the robot's sensor noise: optimistic initial
values make every untried move look good, so the learner tries each one
instead of settling on the first that pays, and with α = 1 one reading replaces
the optimistic guess at once. The measured odds are in docs/performance.md and
tests/learning/test_claims.py.
"""

from __future__ import annotations

#: ``algorithm`` is a name of ``crawlerlib.learning.batch.ALGORITHMS``; ``initial`` is Q₀.
LAB_SETTINGS: dict = {
    "algorithm": "q_learning",
    "alpha": 1.0,
    "gamma": 0.95,
    "epsilon": 0.0,
    "initial": 60.0,
}
