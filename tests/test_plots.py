"""The figures: each returns its axes and draws what it says."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import crawlerlib as cl  # noqa: E402
from crawlerlib import plots  # noqa: E402
from crawlerlib.learning.batch import batch_run  # noqa: E402
from crawlerlib.worlds.crawler import CrawlerSim  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def planned():
    world = cl.recorded_robot()
    V, Q = cl.value_iteration(world, 0.9)
    return world, V, Q


@pytest.fixture(scope="module")
def sweep():
    return batch_run(cl.recorded_robot(), "q_learning", seeds=6, steps=200, epsilon=[0.0, 0.1, 0.3],
                     alpha=0.5)


def texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_q_values_grid_has_four_values_per_cell_and_greedy_arrows(planned):
    world, V, Q = planned
    _, given = plt.subplots()
    ax = plots.q_values(Q, world, ax=given)
    assert ax is given
    assert len(ax.texts) == int(world.valid.sum())  # one number per possible move
    (triangles,) = [c for c in ax.collections if c.__class__.__name__ == "PolyCollection"]
    assert len(triangles.get_paths()) == int(world.valid.sum())
    (arrows,) = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    masked = np.where(world.valid, Q, -np.inf)
    single = (np.isclose(masked, masked.max(axis=1, keepdims=True)).sum(axis=1) == 1).sum()
    assert arrows.N == single > 15  # an arrow wherever one move is best (ties get none)
    assert [t.get_text() for t in ax.get_xticklabels()] == list("ABCDE")
    assert ax.get_ylim()[0] > ax.get_ylim()[1]  # row 0 at the top, as in the editor


def test_q_values_of_an_empty_table_draw_no_arrows():
    world = cl.GridWorld(3, 3)
    ax = plots.q_values(cl.QTable(world), world)
    (arrows,) = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    assert arrows.N == 0


def test_value_map_with_policy_arrows(planned):
    world, V, Q = planned
    ax = plots.value_map(V, world, Q=Q)
    assert np.allclose(ax.images[0].get_array(), V.reshape(5, 5))
    assert "72.6" in texts(ax)  # V(A2) with γ = 0.9
    (arrows,) = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    # A3's arrow points right: +x in data coordinates
    a3 = [i for i, (x, y) in enumerate(arrows.get_offsets()) if round(x) == 0 and round(y) == 3]
    assert len(a3) == 1 and arrows.U[a3[0]] > 0 and arrows.V[a3[0]] == 0
    plots.value_map(V, world, fmt=None, colorbar=False)


def test_reward_per_step_and_running_mean():
    assert np.allclose(plots.running_mean([0, 2, 4, 6], 2), [0, 1, 3, 5])
    ax = plots.reward_per_step([1, 2, 3, 4], window=2, best=5.75)
    raw, mean, best = ax.lines
    assert list(mean.get_ydata()) == [1, 1.5, 2.5, 3.5] and best.get_ydata()[0] == 5.75


def test_cumulative_reward_of_several_runs():
    ax = plots.cumulative_reward(np.ones((3, 10)), label="runs", best=2.0)
    assert len(ax.lines) == 4
    assert ax.lines[0].get_ydata()[-1] == 10 and ax.lines[-1].get_ydata()[-1] == 20


def test_learning_curves_one_per_parameter_value_with_a_spread(sweep):
    ax = plots.learning_curves(sweep, by="epsilon", window=10, best=5.75)
    labels = [line.get_label() for line in ax.lines]
    assert labels[:3] == ["epsilon = 0", "epsilon = 0.1", "epsilon = 0.3"]
    assert len(ax.collections) == 3  # a band per curve
    first = sweep.select(epsilon=0.0).rewards
    expected = np.array([plots.running_mean(r, 10) for r in first]).mean(axis=0)
    assert np.allclose(ax.lines[0].get_ydata(), expected)
    ax = plots.learning_curves(np.ones((4, 50)), spread="std", label="all")
    assert len(ax.lines) == 1
    with pytest.raises(ValueError, match="spread"):
        plots.learning_curves(sweep, spread="bands")
    with pytest.raises(ValueError, match="by="):
        plots.learning_curves(np.ones((2, 5)), by="alpha")


def test_parameter_sweep_final_reward_against_epsilon(sweep):
    ax = plots.parameter_sweep(sweep, "epsilon", last=50)
    mean = ax.lines[0]
    assert list(mean.get_xdata()) == [0.0, 0.1, 0.3]
    expected = [sweep.select(epsilon=e).rewards[:, -50:].mean() for e in (0.0, 0.1, 0.3)]
    assert np.allclose(mean.get_ydata(), expected)
    assert ax.get_xlabel() == "ε"
    ax = plots.parameter_sweep(sweep, "epsilon", metric="gait", best=5.75)
    gaits = [g.reward_per_step for g in sweep.select(epsilon=0.3).greedy_gaits()]
    assert np.isclose(ax.lines[0].get_ydata()[2], np.mean(gaits))
    with pytest.raises(ValueError, match="metric"):
        plots.parameter_sweep(sweep, "epsilon", metric="speed")


def test_pose_strip_draws_each_pose():
    env = CrawlerSim()
    env.reset()
    poses = []
    for action in (cl.Action.DOWN,) * 3 + (cl.Action.RIGHT,):
        env.step(action)
        poses += env.last_poses
    ax = plots.pose_strip(poses, every=10)
    drawn = [p for i, p in enumerate(poses) if i % 10 == 0 or i == len(poses) - 1]
    assert len(ax.lines) == len(drawn) + 1  # an arm per pose and the ground
    assert f"{poses[-1].body_x - poses[0].body_x:.1f} cm" in ax.get_title()
    strip = plots.pose_strip(poses[:3], spacing=40)
    arms = [line.get_xdata()[0] for line in strip.lines[:3]]
    assert np.allclose(np.diff(arms), 40, atol=1e-6)


def test_plots_do_not_import_pyplot_until_a_figure_is_made():
    import subprocess
    import sys

    code = ("import sys, crawlerlib.plots; assert 'matplotlib.pyplot' not in sys.modules; "
            "import crawlerlib as cl; cl.plots")
    subprocess.run([sys.executable, "-c", code], check=True)
