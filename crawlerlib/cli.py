"""The command line: ``python -m crawlerlib ports | learn | fit | grade``.

Learning headless, on the simulator or the robot, with a progress bar::

    python -m crawlerlib learn --sim --steps 300 --save q.npz
    python -m crawlerlib learn --robot /dev/ttyUSB0 --load q.npz --no-learn   # sim → robot
    python -m crawlerlib learn --robot /dev/ttyUSB0 --load q.npz --save q.npz  # learn on
    python -m crawlerlib learn --robot /dev/ttyUSB0 --protocol auto   # v2 if the robot speaks it

``--save`` is checked before a robot is connected (a file name in a folder that can be
written), and refuses to replace a file it did not ``--load`` (a gait learned earlier would
be lost) unless ``--overwrite`` is given. The Q-table is checkpointed every
``--checkpoint-every`` steps and when the run ends: at the end, on a robot fault, on Ctrl+C
or SIGTERM (the run stops after its current step and says where the table is), and, if a
save fails anyway, into a rescue file whose name is printed. ``--load`` the file to go on.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from crawlerlib._cli_safety import StopOnSignals, save_problem
from crawlerlib._validate import check_int, check_number
from crawlerlib.learning.learners import LEARNERS, RANGES
from crawlerlib.learning.policies import RANGES as POLICY_RANGES
from crawlerlib.learning.settings import LAB_SETTINGS

EPSILON_RANGE = POLICY_RANGES["epsilon"]
#: Steps of history a run keeps (its report needs the last 100; a run of a million
#: steps would otherwise keep them all in memory).
HISTORY_LIMIT = 1000
#: ``--checkpoint-every`` for a greedy run with ``--save``: only the final save.
_ONLY_AT_THE_END = 2**62


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m crawlerlib",
                                     description="crawlerlib: reinforcement learning with a "
                                                 "crawling robot, simulated or real.")
    commands = parser.add_subparsers(dest="command", required=True)
    ports = commands.add_parser("ports", help="list the serial ports of this computer")
    ports.set_defaults(run=_ports)

    learn = commands.add_parser(
        "learn", help="learn a gait headless (or run a saved policy)",
        description="Learn a gait headless on the simulator or the robot, or run a saved "
                    "policy greedily.",
        epilog="The learning defaults (--algorithm, --alpha, --gamma, --epsilon, --initial) "
               "are cl.LAB_SETTINGS, the settings the lessons teach (crawlerlib/learning/"
               "settings.py; how often they learn the best gait: docs/performance.md).")
    where = learn.add_mutually_exclusive_group(required=True)
    where.add_argument("--robot", metavar="PORT",
                       help="the robot's port: /dev/ttyUSB0, COM3, socket://host:port, ...")
    where.add_argument("--sim", action="store_true", help="the simulated crawler (CrawlerSim)")
    lab = LAB_SETTINGS
    learn.add_argument("--algorithm", choices=tuple(LEARNERS), default=lab["algorithm"],
                       help="the learner: " + ", ".join(f"{name} ({info.label})" for name, info
                                                        in LEARNERS.items())
                            + " (default: %(default)s)")
    learn.add_argument("--steps", type=int, default=300, help="steps per episode (300)")
    learn.add_argument("--episodes", type=int, default=1, help="episodes (1)")
    learn.add_argument("--alpha", type=float, default=lab["alpha"],
                       help="learning rate α (default: %(default)g)")
    learn.add_argument("--gamma", type=float, default=lab["gamma"],
                       help="discount γ, below 1 (default: %(default)g)")
    learn.add_argument("--epsilon", type=float, default=lab["epsilon"],
                       help="exploration rate ε (default: %(default)g)")
    learn.add_argument("--lam", type=float, default=0.8, help="λ of the trace learners (0.8)")
    learn.add_argument("--initial", type=float, default=lab["initial"],
                       help="initial Q-values; high is optimistic, so every move gets tried "
                            "(default: %(default)g)")
    learn.add_argument("--seed", type=int, default=None, help="seed (reproducible runs)")
    learn.add_argument("--load", metavar="FILE", help="start from this saved Q-table")
    learn.add_argument("--save", metavar="FILE", help="save the Q-table here (checkpointed)")
    learn.add_argument("--overwrite", action="store_true",
                       help="let --save replace an existing file that was not --load-ed")
    learn.add_argument("--no-learn", action="store_true",
                       help="run the loaded policy greedily, learning switched off")
    learn.add_argument("--checkpoint-every", type=int, default=10, metavar="N",
                       help="with --save: save every N steps (10)")
    learn.add_argument("--no-progress", action="store_true", help="no progress bar")
    sim = learn.add_argument_group("simulator (--sim)")
    sim.add_argument("--noise", type=float, default=0.0, help="reward noise in ticks")
    sim.add_argument("--surface", default="tar", help="tar or grass")
    robot = learn.add_argument_group("robot (--robot)")
    robot.add_argument("--protocol", type=_protocol, default=1, metavar="{1,2,auto}",
                       help="the robot protocol: 1 (the paper's, default), 2 (sequence numbers "
                            "and CRC-8; the robot must answer the hello) or auto (2 when the "
                            "robot speaks it, else 1)")
    robot.add_argument("--baudrate", type=int, default=19200)
    robot.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for a reply")
    robot.add_argument("--startup-timeout", type=float, default=3.0,
                       help="seconds to wait for the robot's first answer (Arduino reset)")
    robot.add_argument("--strict", action="store_true", help="replies must echo the type byte")
    robot.add_argument("--invert-encoder", action="store_true", help="negate the rewards")
    robot.add_argument("--reward-scale", type=float, default=1.0, help="multiply the rewards")
    learn.set_defaults(run=_learn)

    fit = commands.add_parser("fit", help="fit the simulator's physics to a measured reward "
                                          "table (system identification)")
    fit.add_argument("table", metavar="TABLE",
                     help="the measured table: a grid world .json or a Teachingbox .gridworld")
    fit.add_argument("--save", metavar="FILE",
                     help="save the fitted simulator here (JSON; cl.CrawlerSim.load reads it)")
    fit.add_argument("--seed", type=int, default=0, help="seed of the search (0)")
    fit.set_defaults(run=_fit)

    grade = commands.add_parser("grade", help="grade a folder of submitted lesson notebooks "
                                              "(runs the students' code)")
    grade.add_argument("folder", metavar="FOLDER", help="the submitted .ipynb notebooks")
    grade.add_argument("--csv", metavar="FILE", help="also write the grades as CSV")
    grade.add_argument("--timeout", type=float, default=300.0,
                       help="seconds each notebook may run in all (300)")
    grade.set_defaults(run=_grade)
    return parser


def _protocol(text: str) -> int | str:
    """``--protocol``'s value as ``CrawlerRobot(protocol=...)`` takes it: 1, 2 or "auto"."""
    choices = {"1": 1, "2": 2, "auto": "auto"}
    if text not in choices:
        raise argparse.ArgumentTypeError(f"must be 1, 2 or auto, got {text!r}")
    return choices[text]


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "learn" and args.no_learn and not args.load:
        parser.error("--no-learn runs a saved policy: give it with --load FILE")
    if args.command == "learn":
        _check_learn_args(parser, args)
    for flag, path, example in (("--save", getattr(args, "save", None), "sim.json"),
                                ("--csv", getattr(args, "csv", None), "grades.csv")):
        if args.command in ("fit", "grade") and path is not None:
            problem = save_problem(path, flag, example)
            if problem:  # before minutes of fitting or grading
                parser.error(problem)
    try:
        return args.run(args)
    except ValueError as error:  # a parameter out of range: say which, like argparse does
        parser.error(str(error))
    except KeyboardInterrupt:  # Ctrl+C outside a run (a run handles its own)
        print(_INTERRUPTED.get(args.command, "interrupted"), file=sys.stderr)
        return 130
    return 2  # pragma: no cover - parser.error exits


_INTERRUPTED = {"learn": "interrupted before learning began: nothing to save",
                "fit": "interrupted: nothing was fitted or saved",
                "grade": "interrupted: no grades were written"}


def _check_learn_args(parser: argparse.ArgumentParser, args) -> None:
    """Refuse what would lose work or fail later, before the robot is connected."""
    if args.checkpoint_every < 1:
        parser.error(f"--checkpoint-every must be at least 1 (save every N steps), "
                     f"got {args.checkpoint_every}")
    try:
        check_int("--steps", args.steps, 1)
        check_int("--episodes", args.episodes, 1)
        for name, value in (("alpha", args.alpha), ("gamma", args.gamma), ("lam", args.lam)):
            RANGES[name].check(f"--{name}", value)
        EPSILON_RANGE.check("--epsilon", args.epsilon)
        check_number("--initial", args.initial)
    except ValueError as error:
        parser.error(str(error))
    if args.gamma == 1:
        parser.error("--gamma must be below 1 on the crawler: its episodes never end by "
                     "themselves, so with γ = 1 the values of a forward gait grow without "
                     "bound (try --gamma 0.9)")
    if args.save is not None:
        problem = save_problem(args.save)
        if problem:
            parser.error(problem)
    if args.save and os.path.exists(args.save) and not args.overwrite and not (
            args.load and os.path.exists(args.load) and os.path.samefile(args.load, args.save)):
        parser.error(f"{args.save} exists already and --save would replace it: to go on learning "
                     f"from it use --load {args.save} --save {args.save}; to replace it, add "
                     f"--overwrite")


def _ports(args) -> int:
    from crawlerlib.robot.ports import describe_ports

    print(describe_ports())
    return 0


def _fit(args) -> int:
    from crawlerlib.worlds import fitting
    from crawlerlib.worlds.gridworld_files import GridWorldFileError, load_gridworld

    try:
        table = load_gridworld(args.table)
    except (OSError, GridWorldFileError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    result = fitting.fit_crawler(table, counts=None, seed=args.seed, progress=True)
    print(result)
    if args.save:
        written = result.sim.save(args.save)
        print(f"Fitted simulator saved to {written}; use it with cl.CrawlerSim.load({str(written)!r})")
    return 0


def _grade(args) -> int:
    from crawlerlib.lessons import grading

    print("Grading runs each student's code with your permissions (a fresh kernel per "
          "notebook).", file=sys.stderr)
    report = grading.grade_folder(args.folder, timeout=args.timeout)
    print(report)
    if args.csv:
        print(f"Grades written to {report.write_csv(args.csv)}")
    return 0


def _make_env(args):
    if args.sim:
        from crawlerlib.worlds.crawler import CrawlerSim

        return CrawlerSim(noise=args.noise, surface=args.surface, seed=args.seed), "the simulator"
    from crawlerlib.robot.environment import CrawlerRobot

    env = CrawlerRobot(args.robot, args.baudrate, timeout=args.timeout,
                       startup_timeout=args.startup_timeout, strict=args.strict,
                       invert_encoder=args.invert_encoder, reward_scale=args.reward_scale,
                       protocol=args.protocol)
    return env, f"the robot on {args.robot} (protocol v{env.protocol_version})"


def _learn(args) -> int:
    import crawlerlib as cl
    from crawlerlib.learning.checkpoint import Checkpoint, SaveRescued
    from crawlerlib.robot.errors import RobotError

    if args.load:  # a damaged or missing file is named before a robot is connected
        try:
            cl.QTable.load(args.load)
        except (OSError, cl.QTableFileError) as error:
            print(f"error: {error}", file=sys.stderr)
            return 1
    try:
        env, where = _make_env(args)
    except RobotError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    try:
        Q = cl.QTable.load(args.load, env) if args.load else cl.QTable(env, args.initial)
    except (OSError, cl.QTableFileError) as error:
        print(f"error: {error}", file=sys.stderr)
        env.close()
        return 1
    if args.no_learn:
        policy = cl.Greedy(Q, seed=args.seed)
    else:
        policy = cl.EpsilonGreedy(Q, args.epsilon, seed=args.seed)
    agent = cl.Agent(policy)
    if not args.no_learn:
        agent.add_observer(LEARNERS[args.algorithm].make(Q, alpha=args.alpha, gamma=args.gamma,
                                                         lam=args.lam, policy=policy))
    experiment = cl.Experiment(agent, env, episodes=args.episodes, steps=args.steps,
                               seed=args.seed, progress=not args.no_progress,
                               history_limit=HISTORY_LIMIT)
    checkpoint = None
    if args.save:
        every = _ONLY_AT_THE_END if args.no_learn else args.checkpoint_every
        checkpoint = Checkpoint(Q, args.save, every=every)
    stopper = StopOnSignals(experiment)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SaveRescued)  # said below, in the CLI's words
            with stopper:
                _say_start(args, where, experiment)
                if checkpoint is not None:
                    checkpoint.run(experiment)
                else:
                    experiment.run()
    except KeyboardInterrupt:  # a second signal while stopping
        stopper.signal = stopper.signal or 2  # SIGINT
    except RobotError as error:
        print(f"error after {experiment.total_steps} steps: {error}", file=sys.stderr)
        if checkpoint is not None:
            print(f"{_saved(checkpoint, args)} (after fixing the robot)", file=sys.stderr)
        env.close()
        return 1
    except OSError as error:  # the save failed, and so did the rescue file
        print(f"error: could not save the Q-table to {args.save}, nor to a rescue file: "
              f"{error}", file=sys.stderr)
        env.close()
        return 1
    try:
        _report(args, env, where, Q, experiment)
    except KeyboardInterrupt:  # Ctrl+C after the run: the table is saved already
        stopper.signal = stopper.signal or 2  # SIGINT
    env.close()
    return _say_end(args, checkpoint, stopper, experiment)


def _say_start(args, where: str, experiment) -> None:
    """One line before the run (a test waits for it before it sends a signal)."""
    what = "Running the greedy policy" if args.no_learn else f"Learning with {args.algorithm}"
    keep = "stops and saves" if args.save else "stops (nothing is saved without --save)"
    print(f"{what} on {where}: {experiment.remaining_steps()} steps at most; Ctrl+C {keep}.",
          flush=True)


def _saved(checkpoint, args) -> str:
    """Where the table is, and how to go on from it."""
    where = checkpoint.written_to
    unsaved = "" if checkpoint.unsaved_steps == 0 else (
        f" (but not the last {checkpoint.unsaved_steps} steps: a save was cut short)")
    return (f"Everything learned so far is saved in {where}{unsaved}; go on with "
            f"--load {where} --save {args.save}")


def _say_end(args, checkpoint, stopper, experiment) -> int:
    """Say where the table is; the exit status (128 + the signal after a stop signal)."""
    status = 0
    if checkpoint is not None and checkpoint.rescued is not None:
        error = checkpoint.save_error
        print(f"error: could not save the Q-table to {args.save} ({error.strerror or error}); "
              f"it is saved in {checkpoint.rescued} instead: once {args.save} can be written, "
              f"go on with --load {checkpoint.rescued} --save {args.save}", file=sys.stderr)
        status = 1
    if stopper.signal is not None:
        saved = _saved(checkpoint, args) if checkpoint is not None else (
            "Nothing was saved (no --save given).")
        print(f"Stopped by {stopper.name} after {experiment.total_steps} steps. {saved}",
              file=sys.stderr)
        return 128 + stopper.signal
    if status == 0 and checkpoint is not None:
        print(f"Q-table saved to {args.save}")
    return status


def _report(args, env, where: str, Q, experiment) -> None:
    import numpy as np

    import crawlerlib as cl

    steps = experiment.total_steps
    what = "Ran the greedy policy" if args.no_learn else f"Learned with {args.algorithm}"
    if steps == 0:
        print(f"{what} for 0 steps on {where}.")
        return
    tail = experiment.history.rewards[-100:]
    print(f"{what} for {steps} steps on {where}: {experiment.total_reward / steps:.2f} reward "
          f"per step on average, {np.mean(tail):.2f} over the last {len(tail)} steps.")
    if args.robot:
        gait = cl.greedy_cycle(Q, env.observed_gridworld(), start=env.state)
        print(f"Learned gait: {gait}  (rewards as observed on the robot)")
    else:
        print(f"Learned gait: {cl.greedy_cycle(Q, env, start=env.state)}")
