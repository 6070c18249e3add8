"""The command line: ``python -m crawlerlib ports`` and ``python -m crawlerlib learn``.

Learning headless, on the simulator or the robot, with a progress bar::

    python -m crawlerlib learn --sim --steps 300 --save q.npz
    python -m crawlerlib learn --robot /dev/ttyUSB0 --load q.npz --no-learn   # sim → robot
    python -m crawlerlib learn --robot /dev/ttyUSB0 --load q.npz --save q.npz  # learn on

``--save`` refuses to replace a file it did not ``--load`` (a gait learned earlier would be
lost) unless ``--overwrite`` is given. On the robot the Q-table is checkpointed every
``--checkpoint-every`` steps and when a fault ends the run; ``--load`` the same file to go
on after reconnecting.
"""

from __future__ import annotations

import argparse
import os
import sys

from crawlerlib.learning.batch import ALGORITHMS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m crawlerlib",
                                     description="crawlerlib: reinforcement learning with a "
                                                 "crawling robot, simulated or real.")
    commands = parser.add_subparsers(dest="command", required=True)
    ports = commands.add_parser("ports", help="list the serial ports of this computer")
    ports.set_defaults(run=_ports)

    learn = commands.add_parser("learn", help="learn a gait headless (or run a saved policy)")
    where = learn.add_mutually_exclusive_group(required=True)
    where.add_argument("--robot", metavar="PORT",
                       help="the robot's port: /dev/ttyUSB0, COM3, socket://host:port, ...")
    where.add_argument("--sim", action="store_true", help="the simulated crawler (CrawlerSim)")
    learn.add_argument("--algorithm", choices=tuple(ALGORITHMS), default="q_learning")
    learn.add_argument("--steps", type=int, default=300, help="steps per episode (300)")
    learn.add_argument("--episodes", type=int, default=1, help="episodes (1)")
    learn.add_argument("--alpha", type=float, default=0.5, help="learning rate α (0.5)")
    learn.add_argument("--gamma", type=float, default=0.9, help="discount γ (0.9)")
    learn.add_argument("--epsilon", type=float, default=0.2, help="exploration rate ε (0.2)")
    learn.add_argument("--lam", type=float, default=0.8, help="λ of the trace learners (0.8)")
    # Optimistic initial values make the robot try every move early: on the simulator
    # α 0.5, ε 0.2, initial 40 hold the best gait after 300 steps in ~98 % of seeds
    # (initial 0: ~27 %), measured with batch_run over 60 seeds.
    learn.add_argument("--initial", type=float, default=40.0,
                       help="initial Q-values (40: optimistic, so every move gets tried)")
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
    robot.add_argument("--baudrate", type=int, default=19200)
    robot.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for a reply")
    robot.add_argument("--startup-timeout", type=float, default=3.0,
                       help="seconds to wait for the robot's first answer (Arduino reset)")
    robot.add_argument("--strict", action="store_true", help="replies must echo the type byte")
    robot.add_argument("--invert-encoder", action="store_true", help="negate the rewards")
    robot.add_argument("--reward-scale", type=float, default=1.0, help="multiply the rewards")
    learn.set_defaults(run=_learn)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "learn" and args.no_learn and not args.load:
        parser.error("--no-learn runs a saved policy: give it with --load FILE")
    if args.command == "learn":
        _check_learn_args(parser, args)
    try:
        return args.run(args)
    except ValueError as error:  # a parameter out of range: say which, like argparse does
        parser.error(str(error))
    return 2  # pragma: no cover - parser.error exits


def _check_learn_args(parser: argparse.ArgumentParser, args) -> None:
    """Refuse what would lose work or fail later, before the robot is connected."""
    if args.checkpoint_every < 1:
        parser.error(f"--checkpoint-every must be at least 1 (save every N steps), "
                     f"got {args.checkpoint_every}")
    if args.save and os.path.exists(args.save) and not args.overwrite and not (
            args.load and os.path.exists(args.load) and os.path.samefile(args.load, args.save)):
        parser.error(f"{args.save} exists already and --save would replace it: to go on learning "
                     f"from it use --load {args.save} --save {args.save}; to replace it, add "
                     f"--overwrite")


def _ports(args) -> int:
    from crawlerlib.robot.ports import describe_ports

    print(describe_ports())
    return 0


def _make_env(args):
    if args.sim:
        from crawlerlib.worlds.crawler import CrawlerSim

        return CrawlerSim(noise=args.noise, surface=args.surface, seed=args.seed), "the simulator"
    from crawlerlib.robot.environment import CrawlerRobot

    env = CrawlerRobot(args.robot, args.baudrate, timeout=args.timeout,
                       startup_timeout=args.startup_timeout, strict=args.strict,
                       invert_encoder=args.invert_encoder, reward_scale=args.reward_scale)
    return env, f"the robot on {args.robot}"


def _learner(name: str, Q, policy, args):
    import crawlerlib as cl

    if name == "expected_sarsa":
        return cl.ExpectedSarsa(Q, policy, alpha=args.alpha, gamma=args.gamma)
    if name in ("q_lambda", "sarsa_lambda"):
        kind = cl.QLambda if name == "q_lambda" else cl.SarsaLambda
        return kind(Q, alpha=args.alpha, gamma=args.gamma, lam=args.lam)
    kind = cl.QLearning if name == "q_learning" else cl.Sarsa
    return kind(Q, alpha=args.alpha, gamma=args.gamma)


def _learn(args) -> int:
    import crawlerlib as cl
    from crawlerlib.learning.checkpoint import Checkpoint
    from crawlerlib.robot.errors import RobotError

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
        agent.add_observer(_learner(args.algorithm, Q, policy, args))
    experiment = cl.Experiment(agent, env, episodes=args.episodes, steps=args.steps,
                               seed=args.seed, progress=not args.no_progress)
    checkpoint = None
    if args.save and not args.no_learn:
        checkpoint = Checkpoint(Q, args.save, every=args.checkpoint_every)
    try:
        if checkpoint is not None:
            checkpoint.run(experiment)
        else:
            experiment.run()
    except RobotError as error:
        print(f"error after {experiment.total_steps} steps: {error}", file=sys.stderr)
        if checkpoint is not None:
            print(f"Everything learned so far is saved in {args.save}; after fixing the robot, "
                  f"go on with --load {args.save} --save {args.save}", file=sys.stderr)
        env.close()
        return 1
    _report(args, env, where, Q, experiment)
    if args.save and args.no_learn:
        Q.save(args.save)
    if args.save:
        print(f"Q-table saved to {args.save}")
    env.close()
    return 0


def _report(args, env, where: str, Q, experiment) -> None:
    import numpy as np

    import crawlerlib as cl

    rewards = experiment.history.rewards
    what = "Ran the greedy policy" if args.no_learn else f"Learned with {args.algorithm}"
    tail = rewards[-100:]
    print(f"{what} for {len(rewards)} steps on {where}: {np.mean(rewards):.2f} reward per step"
          f" on average, {np.mean(tail):.2f} over the last {len(tail)} steps.")
    if args.robot:
        gait = cl.greedy_cycle(Q, env.observed_gridworld(), start=env.state)
        print(f"Learned gait: {gait}  (rewards as observed on the robot)")
    else:
        print(f"Learned gait: {cl.greedy_cycle(Q, env, start=env.state)}")
