"""crawlerlib.contracts as the apps use it: a policy reports its own parameters, a world is checked
against the TabularWorld contract, and the Q-values adapter takes a table or an array."""

from __future__ import annotations

import numpy as np
import pytest

from crawlerlib import contracts
from crawlerlib.learning.policies import EpsilonGreedy, Greedy, Softmax
from crawlerlib.learning.qtable import QTable
from crawlerlib.ui.session import LearningSession, check_environment
from crawlerlib.worlds.gridworld import GridWorld


def test_a_policy_reports_its_parameters_and_an_old_one_falls_back_to_epsilon():
    Q = QTable(GridWorld(2, 2), 0.0)
    assert contracts.loggable_parameters(EpsilonGreedy(Q, 0.25)) == {"epsilon": 0.25}
    assert contracts.loggable_parameters(Softmax(Q, 2.0)) == {"temperature": 2.0}
    assert contracts.loggable_parameters(Greedy(Q)) == {}

    class Old:  # a policy written before the contract had parameters()
        epsilon = 0.4

    assert contracts.loggable_parameters(Old()) == {"epsilon": 0.4}
    assert contracts.loggable_parameters(object()) == {}


def test_the_session_logs_what_the_policy_reports_in_a_demonstration():
    session = LearningSession(GridWorld(3, 3), epsilon=0.3, seed=0)
    session.record(True)
    session.run(5)
    assert np.allclose(session.demonstration.epsilon, 0.3)


def test_an_environment_without_the_tabular_world_contract_is_refused_naming_what_is_missing():
    class Half:
        rows = cols = 2

        def reset(self, *, seed=None, options=None):
            return 0, {}

    with pytest.raises(ValueError, match="env must be .* no step, valid"):
        check_environment(Half())
    check_environment(GridWorld(2, 2))  # the contract's own example


def test_q_values_take_a_table_or_its_array():
    Q = QTable(GridWorld(2, 2), 1.5)
    assert contracts.q_values(Q) is Q.values
    array = np.zeros((4, 4))
    assert contracts.q_values(array) is array
