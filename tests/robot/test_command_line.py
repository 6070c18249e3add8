"""The command line: list ports; learn headless on the simulator or the (virtual) robot."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.cli import main
from crawlerlib.learning.learners import LEARNERS
from crawlerlib.robot.virtual import VirtualRobot


@pytest.fixture
def tcp_robot():
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, start="A3") as robot:
        yield robot


def _robot_args(virtual, *more):
    return ["learn", "--robot", virtual.url, "--timeout", "0.2", "--no-progress", "--seed", "0",
            *more]


def test_ports_lists_pyserials_ports():
    result = subprocess.run([sys.executable, "-m", "crawlerlib", "ports"], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip(), result.stderr
    from crawlerlib.robot.ports import list_ports

    for port in list_ports():
        assert port.device in result.stdout


def test_learn_on_the_robot_save_then_run_greedily(tcp_robot, tmp_path, capsys):
    path = tmp_path / "q.npz"
    assert main(_robot_args(tcp_robot, "--steps", "200", "--alpha", "1", "--epsilon", "0.3",
                            "--save", str(path))) == 0
    out = capsys.readouterr().out
    assert "Learned with q_learning for 200 steps on the robot on socket://" in out
    assert "Learned gait:" in out and "rewards as observed on the robot" in out
    learned = cl.QTable.load(path)
    walked = len(tcp_robot.log)

    assert main(_robot_args(tcp_robot, "--steps", "20", "--load", str(path), "--no-learn")) == 0
    out = capsys.readouterr().out
    assert "Ran the greedy policy for 20 steps" in out
    assert sum(e.command == "WALK_AND_RETURN" for e in tcp_robot.log[walked:]) == 20
    assert np.array_equal(cl.QTable.load(path).values, learned.values)  # nothing was learned


@pytest.mark.parametrize("algorithm", list(LEARNERS))
def test_learn_in_simulation_with_every_algorithm(algorithm, tmp_path, capsys):
    pytest.importorskip("crawlerlib.worlds.crawler")
    path = tmp_path / "q.npz"
    assert main(["learn", "--sim", "--algorithm", algorithm, "--steps", "100", "--seed", "1",
                 "--no-progress", "--save", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"Learned with {algorithm} for 100 steps on the simulator" in out
    assert "Learned gait:" in out and path.exists()


def test_a_fault_on_the_robot_keeps_what_was_learned(tcp_robot, tmp_path, capsys):
    path = tmp_path / "q.npz"
    tcp_robot.inject("drop", command=0x1B, count=1000)
    assert main(_robot_args(tcp_robot, "--steps", "50", "--save", str(path))) == 1
    err = capsys.readouterr().err
    assert "error after 0 steps" in err and "did not answer WALK_AND_RETURN" in err
    assert f"--load {path}" in err and path.exists()


def test_friendly_errors_and_argument_checks(tmp_path, capsys):
    assert main(["learn", "--robot", "/dev/ttyNOPE", "--no-progress"]) == 1
    assert "There is no serial port /dev/ttyNOPE" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["learn", "--sim", "--no-learn"])
    assert "--no-learn runs a saved policy" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["learn", "--sim", "--robot", "x"])
    pytest.importorskip("crawlerlib.worlds.crawler")
    with pytest.raises(SystemExit):
        main(["learn", "--sim", "--epsilon", "1.5", "--no-progress"])
    assert "epsilon must be between 0 and 1, got 1.5" in capsys.readouterr().err
    assert main(["learn", "--sim", "--load", str(tmp_path / "missing.npz")]) == 1
    assert "missing.npz" in capsys.readouterr().err


def test_the_algorithms_are_the_registrys():
    from crawlerlib.cli import build_parser
    from crawlerlib.learning.learners import LEARNERS

    learn = build_parser()._subparsers._group_actions[0].choices["learn"]
    algorithm = next(a for a in learn._actions if a.dest == "algorithm")
    assert tuple(algorithm.choices) == tuple(LEARNERS)
    assert all(info.label in algorithm.help for info in LEARNERS.values())


def test_checkpoint_every_zero_names_the_flag(capsys):
    with pytest.raises(SystemExit):
        main(["learn", "--sim", "--checkpoint-every", "0", "--no-progress"])
    assert "--checkpoint-every must be at least 1" in capsys.readouterr().err


def test_save_refuses_to_replace_a_file_it_did_not_load(tmp_path, capsys):
    pytest.importorskip("crawlerlib.worlds.crawler")
    path = tmp_path / "q.npz"
    learn = ["learn", "--sim", "--steps", "30", "--seed", "1", "--no-progress"]
    assert main([*learn, "--save", str(path)]) == 0
    before = path.read_bytes()
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*learn, "--seed", "2", "--save", str(path)])
    err = capsys.readouterr().err
    assert f"{path} exists already" in err and "--overwrite" in err and f"--load {path}" in err
    assert path.read_bytes() == before  # nothing was replaced
    assert main([*learn, "--load", str(path), "--save", str(path)]) == 0  # learning on is fine
    assert main([*learn, "--seed", "2", "--save", str(path), "--overwrite"]) == 0


def test_the_hardware_guides_commands_parse_and_its_greedy_runs_are_greedy():
    import re
    import shlex
    from pathlib import Path

    from crawlerlib.cli import build_parser

    text = (Path(__file__).parents[2] / "docs" / "hardware.md").read_text(encoding="utf-8")
    blocks = list(re.finditer(r"([^\n]*(?:\n[^\n`]+)*)\n\n```\n(.*?)```", text, re.S))
    commands = [(intro, line) for match in blocks for intro, line in
                [(match.group(1), line) for line in match.group(2).splitlines()]
                if line.startswith("python -m crawlerlib learn")]
    assert commands
    for intro, line in commands:
        args = build_parser().parse_args(shlex.split(line)[3:])
        if "greedy" in intro and args.robot:
            assert args.no_learn and args.load, line  # learning with ε is no greedy run


def _versions_heard(robot) -> list:
    """Spy on the virtual robot: each request it carries out, with its protocol version."""
    heard, execute = [], robot.firmware.execute

    def spy(command):
        heard.append((getattr(command, "name", type(command).__name__),
                      getattr(command, "version", None)))
        return execute(command)

    robot.firmware.execute = spy
    return heard


@pytest.mark.parametrize("flag, v1_only, speaks, hello", [
    ([], False, 1, False),                      # the default: v1, as the paper's robot
    (["--protocol", "1"], False, 1, False),
    (["--protocol", "2"], False, 2, True),
    (["--protocol", "auto"], False, 2, True),
    (["--protocol", "auto"], True, 1, True),    # a v1-only robot: auto falls back to v1
])
def test_learn_speaks_the_protocol_it_is_given(flag, v1_only, speaks, hello, capsys):
    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0, start="A3",
                      v1_only=v1_only) as robot:
        heard = _versions_heard(robot)
        assert main(_robot_args(robot, "--steps", "30", *flag)) == 0
    out = capsys.readouterr().out
    assert f"Learned with q_learning for 30 steps on the robot on {robot.url} (protocol v{speaks})" in out
    walks = [version for kind, version in heard if kind == "WALK_AND_RETURN"]
    assert len(walks) == 30 and set(walks) == {speaks}
    assert any(kind == "Hello" for kind, _ in heard) == (hello and not v1_only)


def test_protocol_2_with_a_v1_only_robot_is_a_clear_error(capsys):
    with VirtualRobot(cl.recorded_robot(), transport="crawler", move_time=0, start="A3",
                      v1_only=True) as robot:
        assert main(_robot_args(robot, "--steps", "5", "--protocol", "2")) == 1
        assert not [e for e in robot.log if e.command == "WALK_AND_RETURN"]
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "hello" in err.lower()


@pytest.mark.parametrize("value", ["3", "v2", "2.0", ""])
def test_a_wrong_protocol_is_named(value, capsys):
    with pytest.raises(SystemExit):
        main(["learn", "--robot", "crawler://nobody", "--protocol", value])
    assert f"--protocol: must be 1, 2 or auto, got {value!r}" in capsys.readouterr().err


def test_a_learner_added_to_the_registry_is_offered_by_the_cli(monkeypatch, capsys):
    """Adding a learner means editing the registry only: the CLI picks it up."""
    pytest.importorskip("crawlerlib.worlds.crawler")
    from crawlerlib.learning.learners import LearnerInfo

    class Backwards(cl.Sarsa):
        """A test learner: SARSA under another name."""

    monkeypatch.setitem(LEARNERS, "backwards", LearnerInfo("backwards", Backwards, "Backwards",
                                                           on_policy=True))
    assert main(["learn", "--sim", "--algorithm", "backwards", "--steps", "20", "--seed", "1",
                 "--no-progress"]) == 0
    assert "Learned with backwards for 20 steps on the simulator" in capsys.readouterr().out
