"""The command line's safety: --save is checked before a run, interrupted runs save and say
where, a failed save is rescued, nonsense settings are refused, the history stays small."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import crawlerlib as cl
import crawlerlib.cli
from crawlerlib.cli import main
from crawlerlib.robot.virtual import VirtualRobot

pytest.importorskip("crawlerlib.worlds.crawler")

LEARN = ["learn", "--sim", "--steps", "40", "--seed", "1", "--no-progress"]


@pytest.fixture(autouse=True)
def home(tmp_path, monkeypatch) -> Path:
    """A home folder of the test's own: a rescued table never lands in the real one."""
    folder = tmp_path / "home"
    folder.mkdir()
    monkeypatch.setenv("HOME", str(folder))
    monkeypatch.setenv("USERPROFILE", str(folder))
    return folder


def refused(capsys, *args) -> str:
    """Run the command line, expect argparse's exit 2, and return what it said."""
    with pytest.raises(SystemExit) as stop:
        main(list(args))
    assert stop.value.code == 2
    return capsys.readouterr().err


@pytest.fixture
def unwritable(tmp_path) -> Path:
    """A folder this user cannot write in (root writes anywhere but in /sys)."""
    if os.name != "posix":
        pytest.skip("POSIX permissions")
    if os.geteuid() == 0:
        return Path("/sys")
    folder = tmp_path / "read-only"
    folder.mkdir(mode=0o555)
    return folder


# --- --save is checked before anything runs --------------------------------------------------


def test_an_empty_save_name_is_refused(capsys):
    assert "--save needs a file name, e.g. --save q.npz" in refused(capsys, *LEARN, "--save", "")


def test_a_folder_is_no_save_file_even_with_overwrite(tmp_path, capsys):
    err = refused(capsys, *LEARN, "--save", str(tmp_path), "--overwrite")
    assert f"--save {tmp_path} is a folder" in err and f"{tmp_path / 'q.npz'}" in err
    assert "IsADirectoryError" not in err


def test_a_save_file_under_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("hello")
    err = refused(capsys, *LEARN, "--save", str(tmp_path / "notes.txt" / "q.npz"))
    assert f"{tmp_path / 'notes.txt'} is a file, not a folder" in err
    assert (tmp_path / "notes.txt").read_text() == "hello"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes")
def test_a_pipe_is_no_save_file(tmp_path, capsys):
    # A pipe of our own, never a real device: a regression here would replace it.
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    err = refused(capsys, *LEARN, "--save", str(pipe), "--overwrite")
    assert f"--save {pipe} is not a regular file" in err
    assert not pipe.is_file()


def test_an_unwritable_folder_is_refused_before_the_robot_is_connected(unwritable, capsys):
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0) as robot:
        err = refused(capsys, "learn", "--robot", robot.url, "--timeout", "0.2", "--no-progress",
                      "--save", str(unwritable / "q.npz"))
        assert robot.log == []  # not a single command went to the robot
    assert f"cannot write in the folder {unwritable}" in err and "choose another --save" in err


def test_a_save_that_fails_during_the_run_is_rescued_and_the_cli_says_where(
        tmp_path, home, monkeypatch, capsys):
    full = tmp_path / "full"
    full.mkdir()
    real_save = cl.QTable.save

    def save(self, path):
        if full in Path(path).parents:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real_save(self, path)

    monkeypatch.setattr(cl.QTable, "save", save)
    assert main([*LEARN, "--save", str(full / "q.npz")]) == 1
    err = capsys.readouterr().err
    rescued = sorted((home / "crawlerlib-rescued").glob("q-rescued-*.npz"))
    assert len(rescued) == 1
    assert f"could not save the Q-table to {full / 'q.npz'}" in err and "No space left" in err
    assert f"it is saved in {rescued[0]}" in err and f"--load {rescued[0]}" in err
    assert "Traceback" not in err
    assert not np.all(cl.QTable.load(rescued[0]).values == 40.0)  # what was learned is there


# --- interrupted runs ------------------------------------------------------------------------


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_saves_now_and_says_where(tmp_path, signum):
    path = tmp_path / "q.npz"
    command = [sys.executable, "-m", "crawlerlib", "learn", "--sim", "--steps", "100000000",
               "--seed", "3", "--no-progress", "--save", str(path),
               "--checkpoint-every", "100000000"]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=Path(__file__).parents[1]) as process:
        started, lines = threading.Event(), []

        def read():  # the run has begun when it says how to stop it
            for line in process.stdout:
                lines.append(line)
                if "stops and saves" in line:
                    started.set()
                    return

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            if not started.wait(timeout=120):  # a safety net: a broken build must not hang
                pytest.fail(f"the run never said it had started: {lines}")
            reader.join()
            process.send_signal(signum)
            out, err = process.communicate(timeout=120)
        finally:
            if process.poll() is None:
                process.kill()
    name = signal.Signals(signum).name
    assert process.returncode == 128 + signum, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert f"Stopped by {name} after" in err and f"saved in {path}" in err, err
    assert f"--load {path} --save {path}" in err
    cl.QTable.load(path, cl.CrawlerSim())  # a whole, loadable table


def test_ctrl_c_before_the_run_begins_is_quiet(monkeypatch, capsys):
    import crawlerlib.worlds.crawler as crawler

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(crawler, "CrawlerSim", interrupted)
    try:
        status = main([*LEARN])
    except KeyboardInterrupt:
        pytest.fail("Ctrl+C before the run escaped as a KeyboardInterrupt")
    assert status == 130
    err = capsys.readouterr().err
    assert "interrupted before learning began: nothing to save" in err

    from crawlerlib.lessons import grading

    monkeypatch.setattr(grading, "grade_folder", interrupted)
    assert main(["grade", "."]) == 130
    assert "interrupted: no grades were written" in capsys.readouterr().err


# --- nonsense settings, memory ------------------------------------------------------------


@pytest.mark.parametrize("gamma", ["1", "1.0"])
def test_gamma_one_is_refused_on_the_crawler(gamma, capsys):
    err = refused(capsys, *LEARN, "--gamma", gamma)
    assert "--gamma must be below 1 on the crawler" in err and "never end" in err


def test_the_history_is_capped_and_the_report_still_counts_every_step(monkeypatch, capsys):
    made = []

    class Recording(cl.Experiment):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.all_rewards = []
            self.add_step_observer(lambda exp, record: self.all_rewards.append(
                record.transition.reward))
            made.append(self)

    monkeypatch.setattr(cl, "Experiment", Recording)
    limit = getattr(crawlerlib.cli, "HISTORY_LIMIT", 1000)
    steps = 4 * limit
    assert main(["learn", "--sim", "--steps", str(steps), "--seed", "2", "--no-progress",
                 "--noise", "1"]) == 0
    experiment, = made
    assert len(experiment.all_rewards) == steps
    assert len(experiment.history) <= limit * 5 // 4
    out = capsys.readouterr().out
    mean, tail = np.mean(experiment.all_rewards), np.mean(experiment.all_rewards[-100:])
    assert f"{mean:.2f} reward per step on average, {tail:.2f} over the last 100 steps" in out


# --- fit and grade: thin commands over the library ----------------------------------------


def test_fit_loads_the_table_fits_with_the_seed_and_saves_the_simulator(tmp_path, monkeypatch,
                                                                      capsys):
    fitting = pytest.importorskip("crawlerlib.worlds.fitting")
    from crawlerlib.worlds.gridworld_files import save_gridworld

    table = tmp_path / "robot.gridworld"
    save_gridworld(cl.recorded_robot(), table)
    calls = []

    class Fitted:
        sim = cl.CrawlerSim(noise=0.5)

        def __str__(self):
            return "FitResult: a fitted simulator"

    def fake_fit(world, **kwargs):
        calls.append((world, kwargs))
        return Fitted()

    monkeypatch.setattr(fitting, "fit_crawler", fake_fit)
    path = tmp_path / "sims" / "sim.json"
    assert main(["fit", str(table), "--seed", "7", "--save", str(path)]) == 0
    (world, kwargs), = calls
    assert np.array_equal(world.rewards, cl.recorded_robot().rewards)
    assert kwargs == {"counts": None, "seed": 7, "progress": True}
    out = capsys.readouterr().out
    assert "FitResult: a fitted simulator" in out and f"saved to {path}" in out
    assert repr(cl.CrawlerSim.load(path)) == repr(Fitted.sim)


def test_fit_names_a_bad_table_or_destination_before_fitting(tmp_path, monkeypatch, capsys):
    fitting = pytest.importorskip("crawlerlib.worlds.fitting")
    monkeypatch.setattr(fitting, "fit_crawler", lambda *a, **k: pytest.fail("fitted anyway"))
    assert main(["fit", str(tmp_path / "missing.json")]) == 1
    assert "missing.json" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{not json")
    assert main(["fit", str(tmp_path / "bad.json")]) == 1
    assert "bad.json" in capsys.readouterr().err
    err = refused(capsys, "fit", str(tmp_path / "bad.json"), "--save", str(tmp_path))
    assert f"--save {tmp_path} is a folder" in err and "sim.json" in err


def _verdict_notebook(path: Path, passed: bool) -> None:
    import nbformat

    verdict = {"exercise": "03.q_update", "passed": passed, "message": "checked"}
    source = ("from IPython.display import display\n"
              f"display({{'application/vnd.crawlerlib.verdict+json': {verdict!r}, "
              "'text/plain': 'checked'}, raw=True)")
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source)]), path)


def test_grade_runs_the_folder_and_writes_the_csv(tmp_path, capsys):
    pytest.importorskip("nbclient")
    pytest.importorskip("crawlerlib.lessons.grading")
    folder = tmp_path / "submissions"
    folder.mkdir()
    _verdict_notebook(folder / "ada.ipynb", True)
    _verdict_notebook(folder / "bob.ipynb", False)
    csv = tmp_path / "grades.csv"
    assert main(["grade", str(folder), "--csv", str(csv), "--timeout", "120"]) == 0
    captured = capsys.readouterr()
    assert "runs each student's code" in captured.err
    assert "ada" in captured.out and "bob" in captured.out and f"written to {csv}" in captured.out
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("student,status,passed,exercises,03.q_update")
    assert lines[1].startswith("ada,ok,1,1,1") and lines[2].startswith("bob,ok,0,1,0")


def test_grade_names_a_bad_folder_timeout_or_csv(tmp_path, capsys):
    pytest.importorskip("crawlerlib.lessons.grading")
    assert "no such folder" in refused(capsys, "grade", str(tmp_path / "nope"))
    assert "timeout must be a positive number" in refused(capsys, "grade", str(tmp_path),
                                                          "--timeout", "0")
    err = refused(capsys, "grade", str(tmp_path), "--csv", "")
    assert "--csv needs a file name, e.g. --csv grades.csv" in err


# --- the defaults ----------------------------------------------------------------------------


def test_learn_s_defaults_are_the_lab_settings_and_the_help_says_so(capsys):
    from crawlerlib.cli import build_parser

    args = build_parser().parse_args(["learn", "--sim"])
    for name, value in cl.LAB_SETTINGS.items():
        assert getattr(args, name) == value, name
    with pytest.raises(SystemExit):
        main(["learn", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "cl.LAB_SETTINGS" in text and "crawlerlib/learning/settings.py" in text
    assert f"(default: {cl.LAB_SETTINGS['alpha']:g})" in text


def test_a_missing_or_damaged_load_file_is_named_before_the_robot_is_connected(tmp_path, capsys):
    damaged = tmp_path / "q.npz"
    damaged.write_bytes(b"PK\x03\x04 not really a zip")
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0) as robot:
        for path in (tmp_path / "missing.npz", damaged):
            assert main(["learn", "--robot", robot.url, "--timeout", "0.2", "--no-progress",
                         "--load", str(path)]) == 1
            assert str(path) in capsys.readouterr().err
        assert robot.log == []  # not a single command went to the robot
