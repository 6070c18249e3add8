"""fit_crawler: bad input, identifiability, the default simulator's goals, and sim.json files."""

import json
import math
import os

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.evaluation import best_gait, greedy_cycle
from crawlerlib.learning.planning import value_iteration
from crawlerlib.worlds.crawler import CrawlerGeometry, CrawlerSim, Surface
from crawlerlib.worlds.crawler_files import CrawlerSimFileError
from crawlerlib.worlds.fit_search import HIGH, LOW, PARAMETERS, batch_tables
from crawlerlib.worlds.fitting import DEFAULT_FIT_SEED, FitResult, compare, fit_crawler


@pytest.fixture(scope="module")
def recorded():
    return cl.recorded_robot()


@pytest.fixture(scope="module")
def default_fit(recorded):
    return compare(CrawlerSim(), recorded)


def random_tables(n: int, seed: int) -> list[np.ndarray]:
    """Tables the physics makes from random parameter sets within the fit's bounds that look
    like a crawler's: some cells move the body, none by more than 60 ticks."""
    rng = np.random.default_rng(seed)
    tables = []
    while len(tables) < n:
        x = LOW + rng.uniform(size=len(LOW)) * (HIGH - LOW)
        ticks, bad = batch_tables(x[None], 5, 5, CrawlerGeometry().substeps)
        table = np.round(ticks[0])
        moving = (np.abs(table).sum(axis=-1) > 0).sum()
        if not bad[0] and moving >= 3 and 5 <= np.abs(table).max() <= 60:
            tables.append(table)
    return tables


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize("table, counts, message", [
    (np.zeros((5, 5, 3)), None, r"table must have the shape \(rows, cols, 4\).*got shape \(5, 5, 3\)"),
    (np.zeros((5, 5)), None, r"table must have the shape \(rows, cols, 4\)"),
    ("table", None, r"table must be a GridWorld or an array"),
    (np.zeros((5, 5, 4)), None, "table is all zeros"),
    (np.ones((1, 1, 4)), None, "at least 2 rows and 2 columns.*1 × 1"),
    (np.ones((1, 5, 4)), None, "at least 2 rows and 2 columns"),
    (np.full((5, 5, 4), np.inf), None, "finite"),
])
def test_bad_tables_are_refused_clearly(table, counts, message):
    with pytest.raises(ValueError, match=message):
        fit_crawler(table, counts=counts)


def test_bad_counts_are_refused_clearly(recorded):
    table = recorded.rewards.copy()
    table[3, 0, 1] = np.nan  # A3 down not known ...
    counts = np.ones((5, 5, 4))
    with pytest.raises(ValueError, match="NaN for A3 down, but counts says it was measured 1 times"):
        fit_crawler(table, counts=counts)  # ... but counted as measured
    counts[2, 1, 3] = -1
    with pytest.raises(ValueError, match="counts must be 0 or more, got -1.0 for B2 right"):
        fit_crawler(recorded, counts=counts)
    with pytest.raises(ValueError, match=r"counts must have the table's shape \(5, 5, 4\)"):
        fit_crawler(recorded, counts=np.ones((5, 5)))
    with pytest.raises(ValueError, match="no measured possible move"):
        fit_crawler(recorded, counts=np.zeros((5, 5, 4)))
    with pytest.raises(ValueError, match="seed must be at least 0"):
        fit_crawler(recorded, seed=-1)


# --- the fit finds tables the physics can make ---------------------------------------------


@pytest.mark.slow
def test_identifiability_random_parameter_sets_and_grass_are_fitted_back_within_a_tick():
    tables = random_tables(20, seed=2026)
    tables.append(CrawlerSim(surface="grass").expected_rewards.reshape(5, 5, 4))
    errors = [fit_crawler(table, seed=0).mae for table in tables]
    assert max(errors) <= 1.0, errors


@pytest.mark.slow
def test_the_fit_is_deterministic_weighted_by_counts_and_ignores_unmeasured_moves():
    (table,) = random_tables(1, seed=7)
    spoiled = table.copy()
    spoiled[4, 2, 0] = np.nan  # never measured
    spoiled[3, 3, 1] += 40.0  # a bad reading, with weight 0
    counts = np.ones((5, 5, 4))
    counts[4, 2, 0] = counts[3, 3, 1] = 0
    first = fit_crawler(spoiled, counts=counts, seed=0)
    again = fit_crawler(spoiled, counts=counts, seed=0)
    assert np.array_equal(first.sim.expected_rewards, again.sim.expected_rewards)
    assert first.geometry == again.geometry
    assert first.mae <= 1.0
    assert np.isnan(first.residual[4, 2, 0]) and np.isnan(first.residual[3, 3, 1])
    simulated = first.sim.expected_rewards.reshape(5, 5, 4)
    assert abs(simulated[3, 3, 1] - table[3, 3, 1]) <= 3  # the true value, not the bad reading


def test_a_progress_bar_when_asked(capsys, monkeypatch, recorded):
    from crawlerlib.worlds import fitting

    monkeypatch.setattr(fitting, "GENERATIONS", 3)  # a short search: only the bar is tested
    monkeypatch.setattr(fitting, "POLISH_GENERATIONS", 2)
    result = fit_crawler(recorded, seed=0, progress=True)
    assert "fitting the simulator" in capsys.readouterr().err
    assert isinstance(result.sim, CrawlerSim)


# --- the default simulator is the fit to the recorded robot --------------------------------


def test_default_simulator_matches_the_recorded_table(default_fit):
    # The goals: MAE ≤ 3 ticks, signs ≥ 90 %, contact cells 17 ± 2.
    assert default_fit.mae <= 3.0
    assert default_fit.sign_agreement >= 0.9
    simulated, measured = default_fit.contact_cells
    assert measured == 17 and abs(simulated - measured) <= 2


def test_default_simulator_transfers_from_the_start_cell(recorded):
    # Planned on the simulator with γ 0.9, walked from A0 on the recorded robot: ≥ 80 % of
    # the robot's best gait (the simulator's best is the robot's A3 ↔ A4 wiggle).
    sim = CrawlerSim()
    robot_best = best_gait(recorded).reward_per_step
    _, q = value_iteration(sim, 0.9)
    assert greedy_cycle(q, recorded, start="A0").reward_per_step >= 0.8 * robot_best
    _, q_far = value_iteration(sim, 0.99)  # far-sighted: from every start
    for start in range(25):
        assert greedy_cycle(q_far, recorded, start=start).reward_per_step >= 0.8 * robot_best


def test_default_simulator_transfer_goals_not_reached_are_pinned(default_fit):
    # Measured and reported (docs/crawler_model.md): from C–E starts γ 0.9 plans on the
    # simulator's D4 ↔ E4 pump (+15, −15: 0 per step), which costs −2.5 per step on the robot;
    # the robot's own gait A3 → B3 → B4 → A4 earns 3.75 of the simulator's 5.50.
    to_robot, to_sim = default_fit.transfer
    assert to_robot < 0 and 0.6 <= to_sim < 0.8


def test_gamma_lesson_holds_on_the_default_simulator():
    sim = CrawlerSim()
    _, near = value_iteration(sim, 0.5)
    _, far = value_iteration(sim, 0.9)
    assert (greedy_cycle(near, sim, start="A0").reward_per_step
            < greedy_cycle(far, sim, start="A0").reward_per_step)


def test_nine_by_thirteen_still_works_with_the_fitted_physics():
    sim = CrawlerSim(9, 13)
    assert best_gait(sim).reward_per_step > 0
    _, q = value_iteration(sim, 0.99)
    assert greedy_cycle(q, sim, start="A0").reward_per_step == pytest.approx(
        best_gait(sim).reward_per_step)


@pytest.mark.slow
def test_refitting_the_recorded_robot_reproduces_the_default(recorded):
    result = fit_crawler(recorded, seed=DEFAULT_FIT_SEED)
    assert np.array_equal(result.sim.expected_rewards, CrawlerSim().expected_rewards)
    frozen, fitted = CrawlerGeometry(), result.geometry
    for p in PARAMETERS:
        if hasattr(frozen, p.name):
            assert getattr(fitted, p.name) == pytest.approx(getattr(frozen, p.name), abs=1e-3)
    assert result.surface.grip == pytest.approx(cl.CrawlerSim().ground.grip, abs=1e-3)


def test_a_fit_result_reads_well(default_fit):
    text = str(default_fit)
    for words in ("mean absolute error", "signs agree", "contact cells", "17 measured",
                  "best gait, measured   A3 → B3 → B4 → A4 → A3: 5.75", "transfer sim → robot",
                  "Residuals", "| row | A | B | C | D | E |"):
        assert words in text
    html = default_fit._repr_html_()
    assert html.startswith("<div>") and "<table>" in html and "mean absolute error" in html
    assert isinstance(default_fit, FitResult) and default_fit.residual.shape == (5, 5, 4)
    assert np.isnan(default_fit.residual[0, 0, 0])  # A0 up is not possible: not compared


# --- sim.json ------------------------------------------------------------------------------


def test_save_and_load_round_trip(tmp_path):
    surface = Surface("fitted", grip=0.7, back_grip=0.5)
    sim = CrawlerSim(4, 6, geometry=CrawlerGeometry(forearm=14.0), surface=surface, noise=1.5,
                     start="B1")
    path = sim.save(tmp_path / "sim.json")
    loaded = CrawlerSim.load(path, seed=3)
    assert (loaded.rows, loaded.cols, loaded.noise) == (4, 6, 1.5)
    assert loaded.label(loaded.state_index(loaded.start)) == "B1"
    assert loaded.geometry == sim.geometry and loaded.ground == surface
    assert np.array_equal(loaded.expected_rewards, sim.expected_rewards)
    assert json.loads(path.read_text())["format"] == "crawlerlib.crawler_sim"
    assert [p.name for p in tmp_path.iterdir()] == ["sim.json"]  # no temporary left behind


def test_an_unlimited_reach_survives_a_round_trip_as_plain_json(tmp_path):
    sim = CrawlerSim(geometry=CrawlerGeometry(hold_reach=math.inf))
    path = sim.save(tmp_path / "sim.json")
    assert "Infinity" not in path.read_text()
    assert CrawlerSim.load(path).geometry.hold_reach == math.inf


@pytest.mark.parametrize("text, message", [
    ("{not json", "not valid JSON"),
    ('{"format": "crawlerlib.crawler_sim", "format": "x"}', "appears twice"),
    ('{"format": "crawlerlib.gridworld", "version": 1}', "not a crawlerlib simulator file"),
    ('{"format": "crawlerlib.crawler_sim", "version": 9}', "version 9"),
    ("[1, 2]", "not a crawlerlib simulator file"),
])
def test_corrupt_or_foreign_files_are_refused(tmp_path, text, message):
    path = tmp_path / "sim.json"
    path.write_text(text)
    with pytest.raises(CrawlerSimFileError, match=message):
        CrawlerSim.load(path)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["geometry"].update(forearm=-2.0), "forearm must be greater than 0"),
    (lambda d: d["surface"].update(grip=3.0), "grip must be between 0 and 1"),
    (lambda d: d["geometry"].pop("claw"), "geometry must be an object with the fields"),
    (lambda d: d.update(rows=1), "rows must be between 2 and 100"),
    (lambda d: d.update(extra=1), "unexpected fields"),
])
def test_damaged_fields_are_refused_with_what_is_wrong(tmp_path, change, message):
    path = CrawlerSim().save(tmp_path / "sim.json")
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
    with pytest.raises(CrawlerSimFileError, match=message):
        CrawlerSim.load(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes are POSIX")
def test_a_device_or_a_pipe_is_refused_before_reading(tmp_path):
    # A link to /dev/zero read until memory ran out, and a FIFO blocked for ever.
    link = tmp_path / "zero.json"
    link.symlink_to("/dev/zero")
    pipe = tmp_path / "pipe.json"
    os.mkfifo(pipe)
    for path in (link, pipe):
        with pytest.raises(CrawlerSimFileError, match="not a simulator file: .*regular file"):
            CrawlerSim.load(path)


def test_a_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(CrawlerSimFileError, match="cannot read simulator file"):
        CrawlerSim.load(tmp_path / "nothing.json")


def test_the_fitted_sim_can_be_saved(tmp_path, default_fit):
    path = default_fit.sim.save(tmp_path / "paper.json")
    assert np.array_equal(CrawlerSim.load(path).expected_rewards, CrawlerSim().expected_rewards)
