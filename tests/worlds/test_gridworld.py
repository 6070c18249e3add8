"""GridWorld and its GridEnv base: moves, walls, terminals, slip, the model, batch sampling."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crawlerlib as cl
from crawlerlib.worlds.actions import ACTION_DELTAS, Action, check_action

UP, DOWN, LEFT, RIGHT = Action.UP, Action.DOWN, Action.LEFT, Action.RIGHT


def numbered_world(rows=3, cols=4, **kwargs):
    """Every (cell, action) has a distinct reward 10 * state + action."""
    rewards = (10 * np.arange(rows * cols)[:, None] + np.arange(4)).reshape(rows, cols, 4)
    return cl.GridWorld(rows, cols, rewards.astype(float), **kwargs)


# --- the Gymnasium contract ---------------------------------------------------------------


@pytest.mark.parametrize("kwargs", [{}, {"slip": 0.3}, {"terminals": ["C2"]}, {"max_steps": 5}])
def test_gymnasium_checker_passes(kwargs):
    check_env(numbered_world(**kwargs), skip_render_check=True)


def test_reset_returns_start_and_info_with_mask_and_label():
    world = numbered_world(start="B1")
    state, info = world.reset(seed=0)
    assert state == world.state_index("B1") == 5
    assert info["label"] == "B1" and info["invalid_action"] is False
    assert info["action_mask"].dtype == np.int8
    assert list(info["action_mask"]) == [1, 1, 1, 1]
    assert world.reset(options={"start": "A0"})[0] == 0


def test_the_action_mask_in_info_is_a_copy():
    world = numbered_world()
    _, info = world.reset()
    info["action_mask"][:] = 0
    assert list(world.reset()[1]["action_mask"]) == [0, 1, 0, 1]


# --- moves --------------------------------------------------------------------------------


def test_each_action_moves_one_joint_as_documented():
    world = numbered_world()
    for action, (d_row, d_col) in zip(Action, ACTION_DELTAS):
        world.reset(options={"start": (1, 1)})
        state, reward, terminated, truncated, info = world.step(action)
        assert world.cell(state) == (1 + d_row, 1 + d_col)
        assert reward == 10 * 5 + action
        assert not terminated and not truncated and not info["invalid_action"]
    world.reset(options={"start": (1, 1)})
    assert world.step(UP)[0] == world.state_index("B0")  # UP lowers the row index


@pytest.mark.parametrize("cell, action", [("A0", UP), ("A0", LEFT), ("D2", DOWN), ("D2", RIGHT)])
def test_impossible_moves_leave_the_state_with_reward_zero_and_a_flag(cell, action):
    world = numbered_world()
    world.reset(options={"start": cell})
    state, reward, terminated, truncated, info = world.step(action)
    assert state == world.state_index(cell)
    assert reward == 0.0 and not terminated
    assert info["invalid_action"] is True
    assert not world.valid[state, action] and world.action_mask(state)[action] == 0


@pytest.mark.parametrize("bad", [4, -1, 1.0, True, "UP", None, np.int64(7)])
def test_actions_outside_0_to_3_are_a_value_error(bad):
    world = numbered_world()
    world.reset()
    with pytest.raises(ValueError, match="action must be one of UP=0, DOWN=1, LEFT=2, RIGHT=3"):
        world.step(bad)
    assert check_action(np.int64(3)) == 3


def test_valid_moves_at_the_borders():
    world = cl.GridWorld(5, 5)
    assert world.valid.sum() == 80  # 2 × 20 horizontal + 2 × 20 vertical neighbours
    assert world.valid_actions("A0") == [DOWN, RIGHT]
    assert world.valid_actions("E4") == [UP, LEFT]
    assert world.valid_actions("C2") == list(Action)


def test_walls_block_both_sides_by_default_and_can_be_removed():
    world = numbered_world()
    world.set_wall("B1", "RIGHT")
    assert not world.valid[world.state_index("B1"), RIGHT]
    assert not world.valid[world.state_index("C1"), LEFT]
    world.reset(options={"start": "B1"})
    assert world.step(RIGHT)[0] == world.state_index("B1")
    world.set_wall("B1", RIGHT, wall=False)
    assert world.valid[world.state_index("C1"), LEFT]
    world.set_wall("B1", "DOWN", both_sides=False)
    assert world.valid[world.state_index("B2"), UP] and not world.valid[5, DOWN]


def test_entering_a_terminal_cell_ends_the_episode():
    world = numbered_world(terminals=["B0"])
    world.reset()
    assert world.step(RIGHT)[2] is True
    world.set_terminal("B0", False)
    world.reset()
    assert world.step(RIGHT)[2] is False


def test_episodes_are_truncated_after_max_steps():
    world = numbered_world(max_steps=3)
    world.reset()
    flags = [world.step(DOWN if i % 2 == 0 else UP)[3] for i in range(3)]
    assert flags == [False, False, True]


def test_set_reward_accepts_action_names_and_validates():
    world = cl.GridWorld(2, 2)
    world.set_reward("A0", "right", 5)
    assert world.rewards[0, 0, RIGHT] == 5
    with pytest.raises(ValueError, match="action must be UP, DOWN, LEFT or RIGHT"):
        world.set_reward("A0", "sideways", 1)
    with pytest.raises(ValueError, match="reward must be a number"):
        world.set_reward("A0", RIGHT, float("nan"))


def test_copy_is_independent():
    world = numbered_world(terminals=["D2"], slip=0.2, start="B1")
    twin = world.copy()
    twin.set_reward("A0", RIGHT, -99)
    twin.set_wall("A0", DOWN)
    assert world.rewards[0, 0, RIGHT] == 3 and world.valid[0, DOWN]
    assert twin.terminal[2, 3] and twin.slip == 0.2 and twin.start == (1, 1)


def test_render_ansi_marks_the_current_cell():
    world = cl.GridWorld(2, 3, render_mode="ansi")
    world.reset(options={"start": "C1"})
    assert world.render().splitlines()[-1].split() == ["1", ".", ".", "@"]
    assert cl.GridWorld(2, 3).render() is None


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    ({"rows": 0}, "rows must be between 1 and 1000, got 0"),
    ({"cols": 2.5}, "cols must be a whole number, got 2.5"),
    ({"rows": 1, "cols": 1}, "at least 2 cells"),
    ({"rewards": np.zeros((5, 5, 3))}, r"rewards must have shape \(5, 5, 4\)"),
    ({"rewards": np.full((5, 5, 4), np.nan)}, "rewards must be finite"),
    ({"walls": np.zeros((5, 4, 4))}, r"walls must have shape \(5, 5, 4\)"),
    ({"slip": 1.5}, "slip must be between 0 and 1, got 1.5"),
    ({"slip": "a lot"}, "slip must be a number"),
    ({"max_steps": 0}, "max_steps must be at least 1, got 0"),
    ({"start": "Z9"}, "outside the 5 × 5 grid"),
    ({"terminals": ["A7"]}, "outside the 5 × 5 grid"),
    ({"render_mode": "human"}, "render_mode must be None or 'ansi'"),
])
def test_bad_constructor_arguments_name_the_parameter(kwargs, message):
    args = {"rows": 5, "cols": 5, **kwargs}
    with pytest.raises(ValueError, match=message):
        cl.GridWorld(args.pop("rows"), args.pop("cols"), **args)


# --- the model and sampling ---------------------------------------------------------------


def test_deterministic_model_has_one_certain_outcome():
    world = numbered_world(terminals=["D0"])
    model = world.model()
    assert model.next_states.shape == (12, 4, 1) and model.deterministic
    assert np.array_equal(model.successor(), world.successor)
    assert np.array_equal(model.rewards, np.where(world.valid, world.expected_rewards, 0))
    assert model.terminal[3] and model.terminal.sum() == 1


def test_slippery_model_probabilities_and_expected_rewards():
    world = numbered_world(slip=0.4)
    model = world.model()
    assert not model.deterministic
    assert np.allclose(model.probs.sum(-1), 1.0)
    s = world.state_index("A0")  # two possible moves: DOWN, RIGHT
    # intended DOWN: 0.6 + 0.4 / 2; slips RIGHT with 0.4 / 2
    assert np.allclose(model.probs[s, DOWN], [0, 0.8, 0, 0.2])
    assert model.rewards[s, DOWN] == pytest.approx(0.8 * 1 + 0.2 * 3)


def test_slip_frequencies_of_step_match_the_model():
    world = numbered_world(slip=0.5)
    world.reset(seed=1)
    counts = np.zeros(4)
    for _ in range(4000):
        world.reset(options={"start": "B1"})
        _, _, _, _, info = world.step(RIGHT)
        counts[info["executed_action"]] += 1
    expected = world.model().probs[world.state_index("B1"), RIGHT] * 4000
    assert np.all(np.abs(counts - expected) < 4 * np.sqrt(expected) + 1)


def test_sample_batch_matches_the_model_distribution_and_rewards():
    world = numbered_world(slip=0.3)
    model = world.model()
    rng = np.random.default_rng(0)
    states = np.repeat(np.arange(world.n_states), 4)
    actions = np.tile(np.arange(4), world.n_states)
    possible = world.valid[states, actions]
    states, actions = states[possible], actions[possible]
    n = 3000
    next_states, rewards, terminated = world.sample_batch(np.repeat(states, n), np.repeat(actions, n), rng)
    next_states, rewards = next_states.reshape(-1, n), rewards.reshape(-1, n)
    for i, (s, a) in enumerate(zip(states, actions)):
        p = np.bincount(next_states[i], minlength=world.n_states) / n
        expected = np.zeros(world.n_states)
        np.add.at(expected, model.next_states[s, a], model.probs[s, a])
        assert np.abs(p - expected).max() < 0.04
        assert rewards[i].mean() == pytest.approx(model.rewards[s, a], abs=0.04 * 40)
    assert not terminated.any()


def test_sample_batch_of_a_deterministic_world_equals_step():
    world = numbered_world(terminals=["D2"])
    states = np.arange(world.n_states).repeat(4)
    actions = np.tile(np.arange(4), world.n_states)
    ok = world.valid[states, actions]
    nxt, rew, term = world.sample_batch(states[ok], actions[ok], np.random.default_rng(0))
    for s, a, s2, r, t in zip(states[ok], actions[ok], nxt, rew, term):
        world.reset(options={"start": int(s)})
        got = world.step(int(a))
        assert (got[0], got[1], got[2]) == (s2, r, t)


# --- TabularModel -------------------------------------------------------------------------


def model_arrays(n=3, k=2):
    next_states = np.zeros((n, 4, k), dtype=int)
    probs = np.full((n, 4, k), 1.0 / k)
    return dict(next_states=next_states, probs=probs, rewards=np.zeros((n, 4)),
                valid=np.ones((n, 4), bool), terminal=np.zeros(n, bool))


def test_a_hand_made_model_plans():
    arrays = model_arrays()
    arrays["rewards"][:, 0] = 1.0
    model = cl.TabularModel(**arrays)
    V, _ = cl.value_iteration(model, gamma=0.5)
    assert np.allclose(V, 2.0) and model.n_states == 3 and not model.deterministic


@pytest.mark.parametrize("change, message", [
    ({"rewards": np.zeros((3, 3))}, r"rewards must have shape \(3, 4\)"),
    ({"valid": np.ones((2, 4), bool)}, r"valid must have shape \(3, 4\)"),
    ({"terminal": np.zeros(4, bool)}, r"terminal must have shape \(3,\)"),
    ({"probs": np.full((3, 4, 3), 1 / 3)}, r"next_states and probs must both have shape \(3, 4, K\)"),
    ({"next_states": np.full((3, 4, 2), 3)}, "next_states must be state numbers between 0 and 2"),
    ({"probs": np.full((3, 4, 2), 0.4)}, "probs must be non-negative and sum to 1"),
    ({"probs": np.stack([np.full((3, 4), 1.5), np.full((3, 4), -0.5)], -1)}, "non-negative"),
    ({"rewards": np.full((3, 4), np.nan)}, "rewards must be finite"),
])
def test_bad_models_are_refused_where_they_are_made(change, message):
    with pytest.raises(ValueError, match=message):
        cl.TabularModel(**{**model_arrays(), **change})


def test_as_gridworld_gives_the_world_itself_or_the_simulators_table():
    from crawlerlib.worlds.gridworld import as_gridworld

    world = cl.GridWorld(2, 3)
    assert as_gridworld(world) is world
    sim = cl.CrawlerSim()
    assert np.array_equal(as_gridworld(sim).rewards, sim.to_gridworld().rewards)
    with pytest.raises(ValueError, match="world must be a GridWorld"):
        as_gridworld("A3")
