"""CrawlerSim: the Gymnasium contract, the realism knobs, and the calibration claims."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from crawlerlib.learning.evaluation import best_gait, greedy_cycle
from crawlerlib.learning.planning import value_iteration
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.crawler import CrawlerGeometry, CrawlerSim, Pose
from crawlerlib.worlds.gridworld import GridWorld

UP, DOWN, LEFT, RIGHT = Action.UP, Action.DOWN, Action.LEFT, Action.RIGHT


def table(sim: CrawlerSim) -> np.ndarray:
    return sim.expected_rewards.reshape(sim.rows, sim.cols, 4)


# --- the Gymnasium contract ----------------------------------------------------------------


@pytest.mark.parametrize("rows, cols", [(5, 5), (9, 13)])
def test_passes_gymnasiums_checker(rows, cols):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(CrawlerSim(rows, cols, noise=1.0, seed=0), skip_render_check=True)


def test_spaces_start_and_a_continuing_task():
    sim = CrawlerSim()
    assert sim.observation_space.n == 25 and sim.action_space.n == 4
    state, info = sim.reset(seed=1)
    assert sim.label(state) == "A0" and info["label"] == "A0"
    for i in range(500):
        _, _, terminated, truncated, _ = sim.step(sim.valid_actions()[i % 2])
        assert not terminated and not truncated


def test_max_steps_truncates():
    sim = CrawlerSim(max_steps=3)
    sim.reset()
    assert [sim.step(DOWN)[3] for _ in range(3)] == [False, False, True]


def test_impossible_move_stays_with_zero_reward_even_with_noise():
    sim = CrawlerSim(noise=5.0, seed=0)
    sim.reset()
    state, reward, _, _, info = sim.step(UP)  # A0: the arm is already up
    assert (state, reward, info["invalid_action"]) == (0, 0.0, True)


def test_render_ansi_shows_the_cell_and_the_body():
    sim = CrawlerSim(render_mode="ansi")
    sim.reset()
    text = sim.render()
    assert "@" in text and "body x = 0.0 cm on tar" in text


def test_nine_by_thirteen_like_berkeley():
    sim = CrawlerSim(9, 13)
    assert sim.n_states == 117 and table(sim).shape == (9, 13, 4)
    gait = best_gait(sim)
    assert gait.reward_per_step > 0
    assert np.all(table(sim)[0] == 0) and sim.contact.any() and not sim.contact.all()
    # As on 5 × 5 the best gait is a planted wiggle in the first column (docs/crawler_model.md).
    assert all(sim.contact.reshape(-1)[sim.state_index(c)] for c in gait.cells)
    assert all(c[0] == "A" for c in gait.cells)


# --- the model -----------------------------------------------------------------------------


def test_to_gridworld_is_the_expected_table():
    sim = CrawlerSim(noise=3.0)
    world = sim.to_gridworld()
    assert isinstance(world, GridWorld)
    assert world.rewards.shape == (5, 5, 4)
    assert np.array_equal(world.rewards, table(sim))
    assert np.all(world.rewards.reshape(25, 4)[~sim.valid] == 0)
    world.rewards[...] = 1.0  # the student's copy
    assert not np.all(sim.expected_rewards == 1.0)


def test_table_is_computed_once_per_setting():
    same = np.shares_memory
    assert same(CrawlerSim().expected_rewards, CrawlerSim(noise=2.0).expected_rewards)
    assert not same(CrawlerSim().expected_rewards, CrawlerSim(surface="grass").expected_rewards)
    with pytest.raises(ValueError):
        CrawlerSim().expected_rewards[0, 0] = 1.0  # read-only: the cache cannot be spoiled


# --- noise, seeds, surfaces, the DIP switch ------------------------------------------------


def rewards_of(sim: CrawlerSim, cell: str, action: int, n: int) -> np.ndarray:
    out = np.empty(n)
    s = sim.state_index(cell)
    for i in range(n):
        sim.state = s
        out[i] = sim.step(action)[1]
    return out


def test_noise_has_the_configured_std_around_the_table():
    sim = CrawlerSim(noise=2.0, seed=3)
    sim.reset()
    rewards = rewards_of(sim, "C4", RIGHT, 20_000)
    expected = table(sim)[4, 2, RIGHT]
    assert rewards.mean() == pytest.approx(expected, abs=0.06)  # 4 standard errors
    assert rewards.std() == pytest.approx(2.0, rel=0.03)


def test_no_noise_gives_the_table_exactly():
    sim = CrawlerSim()
    sim.reset()
    assert np.all(rewards_of(sim, "D2", RIGHT, 10) == table(sim)[2, 3, RIGHT])


def test_seeds_reproduce_runs():
    def run(seed):
        sim = CrawlerSim(noise=1.0, seed=seed)
        sim.reset()
        return rewards_of(sim, "C3", DOWN, 5)

    assert np.array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))
    a, b = CrawlerSim(noise=1.0), CrawlerSim(noise=1.0)
    a.reset(seed=4), b.reset(seed=4)
    assert np.array_equal(rewards_of(a, "C3", DOWN, 5), rewards_of(b, "C3", DOWN, 5))


def test_surface_changes_the_table_at_the_given_step():
    sim = CrawlerSim(surface_change_at=10)
    tar = CrawlerSim().expected_rewards
    grass = CrawlerSim(surface="grass").expected_rewards
    assert not np.array_equal(tar, grass)
    sim.reset()
    for _ in range(4):
        sim.step(DOWN)  # to A4, where the tip is planted
    for i in range(4, 14):  # steps 0-9 on tar, from step 10 on grass
        s = sim.state
        a = RIGHT if sim.cell(s)[1] < 2 else LEFT
        _, reward, _, _, info = sim.step(a)
        assert reward != 0
        assert info["surface"] == sim.surface == ("tar" if i < 10 else "grass")
        assert reward == (tar if i < 10 else grass)[s, a]
    sim.reset()
    assert sim.surface == "tar" and np.array_equal(sim.expected_rewards, tar)


def test_grass_grips_less_and_changes_the_best_gait():
    tar, grass = CrawlerSim(), CrawlerSim(surface="grass")
    assert best_gait(grass).reward_per_step < best_gait(tar).reward_per_step
    assert best_gait(grass).cells != best_gait(tar).cells


def test_set_surface_lasts_beyond_reset():
    sim = CrawlerSim()
    sim.set_surface("grass")
    assert sim.surface == "grass"
    sim.reset()
    assert sim.surface == "grass"
    assert np.array_equal(sim.expected_rewards, CrawlerSim(surface="grass").expected_rewards)


def test_inverted_encoder_negates_the_rewards_but_not_the_motion():
    plain, inverted = CrawlerSim(), CrawlerSim(invert_encoder=True)
    assert np.array_equal(inverted.expected_rewards, -plain.expected_rewards)
    inverted.reset()
    inverted.state = inverted.state_index("C4")
    _, reward, _, _, info = inverted.step(RIGHT)
    assert reward < 0 and info["displacement_cm"] > 0 and inverted.body_x > 0
    plain.invert_encoder = True  # the DIP switch flipped later
    assert np.array_equal(plain.expected_rewards, inverted.expected_rewards)
    assert best_gait(inverted).reward_per_step == best_gait(plain).reward_per_step > 0


# --- sample_batch --------------------------------------------------------------------------


def test_sample_batch_matches_step_statistically():
    sim = CrawlerSim(noise=1.5, seed=0)
    sim.reset()
    rng = np.random.default_rng(1)
    n = 4000
    for cell, action in [("C3", RIGHT), ("D2", UP), ("A0", DOWN), ("A0", UP), ("E4", LEFT)]:
        s = sim.state_index(cell)
        by_step = rewards_of(sim, cell, action, n)
        next_states, by_batch, terminated = sim.sample_batch(
            np.full(n, s), np.full(n, int(action)), rng)
        assert np.all(next_states == sim.successor[s, action]) and not terminated.any()
        assert by_batch.mean() == pytest.approx(by_step.mean(), abs=4 * 1.5 * np.sqrt(2 / n))
        assert by_batch.std() == pytest.approx(by_step.std(), rel=0.08, abs=1e-12)


def test_sample_batch_uses_the_current_surface_and_inversion():
    sim = CrawlerSim(invert_encoder=True)
    sim.set_surface("grass")
    states = np.arange(25).repeat(4)
    actions = np.tile(np.arange(4), 25)
    _, rewards, _ = sim.sample_batch(states, actions, np.random.default_rng(0))
    assert np.array_equal(rewards, sim.expected_rewards.reshape(-1))


# --- poses ---------------------------------------------------------------------------------


def test_poses_of_a_move_run_from_before_to_after():
    sim = CrawlerSim(record_poses=True)
    sim.reset()
    sim.state = sim.state_index("C3")
    before = sim.pose()
    _, _, _, _, info = sim.step(RIGHT)
    poses = info["poses"]
    assert len(poses) == sim.geometry.substeps + 1 and all(isinstance(p, Pose) for p in poses)
    assert poses[0] == before
    assert poses[-1] == sim.pose() and poses[-1].body_x == pytest.approx(sim.body_x)
    assert poses[-1].elbow_angle < poses[0].elbow_angle  # the forearm swung back
    assert sim.last_poses is poses


def test_an_impossible_move_has_one_pose():
    sim = CrawlerSim(record_poses=True)
    sim.reset()
    assert sim.step(LEFT)[4]["poses"] == [sim.pose("A0")]


def test_a_new_geometry_gives_a_new_table():
    sim = CrawlerSim()
    before = sim.expected_rewards.copy()
    sim.geometry = CrawlerGeometry(forearm=9.0)
    assert not np.array_equal(sim.expected_rewards, before)
    assert np.array_equal(sim.expected_rewards,
                          CrawlerSim(geometry=CrawlerGeometry(forearm=9.0)).expected_rewards)


def test_last_poses_are_there_without_recording():
    sim = CrawlerSim()
    sim.reset()
    assert sim.last_poses == [sim.pose()]
    _, _, _, _, info = sim.step(DOWN)
    assert "poses" not in info and len(sim.last_poses) == sim.geometry.substeps + 1
    sim.step(UP)
    assert sim.last_poses[0].shoulder_angle < sim.last_poses[-1].shoulder_angle  # arm lifted


def test_pose_of_any_cell():
    sim = CrawlerSim()
    up, down = sim.pose("A0"), sim.pose("E4", body_x=3.0)
    assert not up.contact and up.body_pitch == 0.0 and up.body_x == 0.0
    assert down.contact and down.body_pitch > 0 and down.tip[1] == pytest.approx(0.0, abs=1e-9)
    assert down.rear_wheel == pytest.approx((3.0, sim.geometry.wheel_radius))


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, message", [
    (dict(noise=-1.0), "noise must be between 0 and 1000, got -1.0"),
    (dict(surface="ice"), "surface must be one of 'tar', 'grass', got 'ice'"),
    (dict(surface=3), "surface must be one of 'tar', 'grass', got 3"),
    (dict(surface_change_at=-1), "surface_change_at must be at least 0, got -1"),
    (dict(invert_encoder="yes"), "invert_encoder must be True or False, got 'yes'"),
    (dict(rows=1), "rows must be between 2 and 100, got 1"),
    (dict(geometry="big"), "geometry must be a CrawlerGeometry"),
    (dict(geometry=CrawlerGeometry(shoulder=(-30.0, 4.0))), "behind the rear axle"),
    (dict(start="Z9"), "outside the 5 × 5 grid"),
])
def test_parameters_are_validated(kwargs, message):
    with pytest.raises(ValueError, match=message):
        CrawlerSim(**kwargs)


def test_set_surface_is_validated():
    with pytest.raises(ValueError, match="surface must be one of"):
        CrawlerSim().set_surface("sand")


# --- the calibration claims: like the recorded robot (the fit's goals: tests/worlds/test_fitting.py)


def test_table_has_the_structure_of_the_recorded_robot():
    sim = CrawlerSim()
    rewards, contact = table(sim), sim.contact
    assert np.all(rewards[0] == 0)  # arm up: the tip is in the air
    assert not contact[:2].any() and contact[3:].all()  # the tip touches down from row 2 on
    assert rewards[1, 3, DOWN] > 0 and rewards[1, 4, DOWN] > 0  # ... first on the way from D1, E1
    valid = sim.valid.reshape(5, 5, 4)
    for action, sign in ((DOWN, 1), (RIGHT, 1), (UP, -1), (LEFT, -1)):
        assert np.all(np.sign(rewards[..., action][valid[..., action]]) * sign >= 0)
    moving = (np.abs(rewards).sum(axis=-1) > 0).sum()
    assert 15 <= moving <= 19  # the recorded robot: 17 cells with a non-zero move
    assert 15 <= np.abs(rewards).max() <= 35  # ticks of the same size as the robot's


def test_reverse_moves_cost_less_than_the_strokes_like_the_recorded_robot():
    # Recorded: A3↓ +19 but A4↑ −8. The far tip slides while it pulls the body back.
    sim = CrawlerSim()
    rewards = table(sim)
    assert rewards[3, 0, DOWN] > 0 > rewards[4, 0, UP] > -rewards[3, 0, DOWN] / 2
    assert 0 < rewards[4, 0, RIGHT] + rewards[4, 1, LEFT] < rewards[4, 0, RIGHT]


def test_best_gait_stays_on_the_ground_like_the_recorded_robots():
    # The recorded robot's best gait A3 → B3 → B4 → A4 (5.75) never lifts the tip.
    sim = CrawlerSim()
    gait = best_gait(sim)
    assert all(sim.contact.reshape(-1)[sim.state_index(c)] for c in gait.cells)
    assert "A3" in gait.cells and gait.reward_per_step >= 4


def test_far_sighted_planning_finds_the_best_gait_and_near_sighted_a_worse_one():
    sim = CrawlerSim()
    best = best_gait(sim).reward_per_step
    _, q_far = value_iteration(sim, 0.99)
    _, q_lab = value_iteration(sim, 0.9)
    _, q_near = value_iteration(sim, 0.5)
    for start in range(sim.n_states):
        assert greedy_cycle(q_far, sim, start=start).reward_per_step == pytest.approx(best)
        assert greedy_cycle(q_near, sim, start=start).reward_per_step < best - 1
    assert greedy_cycle(q_lab, sim, start="A0").reward_per_step == pytest.approx(best)


def test_readme_example_runs():
    import crawlerlib as cl

    env = CrawlerSim(noise=1.0, seed=0)
    Q = cl.QTable(env, initial=0.0)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.1))
    agent.add_observer(cl.QLearning(Q, alpha=0.3, gamma=0.9))
    cl.Experiment(agent, env, episodes=1, steps=300, seed=0).run()
    assert len(greedy_cycle(Q, env).cells) >= 1
