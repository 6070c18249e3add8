"""Learning: Q-table, policies, learners, planning, experiments, evaluation, batch runs."""
