"""Checks for the lessons' exercises: run the student's function, say what is wrong.

Every check calls the student's function on a few cases chosen to catch the
classic bugs (an inverted ε comparison, always-random actions, a TD error with
the wrong sign, the wrong γ, the row and column swapped ...), shows what came
out and a hint that names the mistake, and returns a :class:`Verdict` that is
true when everything is right (it acts as ``True``/``False``). The expected
answer is shown only after repeated wrong tries, and never for design tasks
(a reward model, a gait, a choice of settings); see :mod:`.verdicts` for how a
verdict is displayed (HTML in a notebook, text elsewhere, a record for grading).
A function that still raises ``NotImplementedError`` (the stub in the student
notebooks) gets "not done yet", never a traceback.

Where a wrong answer matches a known bug exactly, the hint names that bug; the
known bugs are computed by small "wrong on purpose" versions of the right
answer, so the diagnosis is a comparison, not a guess.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable

import numpy as np

from crawlerlib.lessons.verdicts import (  # noqa: F401 (re-exported for the lessons and tests)
    FAIL,
    PASS,
    REVEAL_AFTER,
    TODO,
    TRIES,
    VERDICT_MIMETYPE,
    Verdict,
    forget_tries,
    reveal_note,
    show,
)
from crawlerlib.worlds.actions import ACTION_DELTAS, Action
from crawlerlib.worlds.gridworld import as_gridworld

_NOT_DONE_HINT = ("replace the line `raise NotImplementedError(...)` (or the `...`) with your code, "
                  "then run your cell and this one again")


class _Outcome(Exception):
    """Raised inside a check to stop at the first problem found.

    ``reveal`` holds the lines that give the answer away (the expected value):
    they are shown only after repeated wrong tries.
    """

    def __init__(self, lines: list[str], reveal: list[str] | None = None) -> None:
        super().__init__("\n".join(lines))
        self.lines = lines
        self.reveal = reveal or []


def _fmt(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        return np.array2string(np.round(value, 4), separator=", ")
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.4g}"
    return repr(value)


def _call(name: str, fn: Callable, case: str, *args):
    """Call the student's function; turn a stub or a crash into feedback."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return fn(*args)
    except NotImplementedError:
        raise _Outcome([f"{TODO} {name}: not done yet — {_NOT_DONE_HINT}."]) from None
    except Exception as error:  # the student's code may raise anything
        raise _Outcome([f"{FAIL} {name} raised {type(error).__name__}: {error}",
                        f"  case:  {case}",
                        "  hint:  read the last line of the error; run your function by hand on "
                        "this case to see where it fails."]) from None


def _wrong(name: str, case: str, expected, got, hint: str, secret: bool | None = None) -> _Outcome:
    """A wrong answer. The expected value is kept back (shown after repeated tries) when it
    is ``secret``: by default unless it is a description in words ("a whole number")."""
    secret = not isinstance(expected, str) if secret is None else secret
    lines = [f"{FAIL} {name}: not right yet.", f"  case:     {case}",
             f"  got:      {_fmt(got)}", f"  hint:     {hint}"]
    if secret:
        return _Outcome(lines, reveal=[f"  expected: {_fmt(expected)}"])
    return _Outcome(lines[:2] + [f"  expected: {_fmt(expected)}"] + lines[2:])


def _is_stub_value(value) -> bool:
    return value is None or value is Ellipsis


def _slug(name: str) -> str:
    return "_".join(name.lower().replace("-", " ").split())


def _report(name: str, body: Callable[[], list[str]], lesson: str, *, design: bool = False) -> Verdict:
    """Run a check body, show its verdict, and return it (true when the exercise passed).

    A wrong answer counts as a try of the exercise ``<lesson>.<name>``; its expected
    answer is shown from the :data:`REVEAL_AFTER`-th wrong try on, never for a
    ``design`` task (those have many right answers).
    """
    exercise = f"{lesson}.{_slug(name)}"
    try:
        notes = body()
    except _Outcome as outcome:
        lines = list(outcome.lines)
        if lines[0].startswith(FAIL):
            TRIES[exercise] += 1
            if outcome.reveal and not design:
                if TRIES[exercise] >= REVEAL_AFTER:
                    lines[2:2] = outcome.reveal
                else:
                    lines.append("  " + reveal_note(exercise))
        return show(Verdict(False, exercise, "\n".join(lines)))
    message = "\n".join([f"{PASS} {name}: correct."] + [f"  {n}" for n in notes])
    return show(Verdict(True, exercise, message))


def _diagnose(got, candidates: dict[str, object], default: str) -> str:
    """The hint of the first known bug whose output equals ``got``."""
    for hint, value in candidates.items():
        try:
            if np.allclose(np.asarray(got, dtype=float), np.asarray(value, dtype=float)):
                return hint
        except (TypeError, ValueError):
            continue
    return default


def _number(name: str, case: str, value, what: str = "a number") -> float:
    if _is_stub_value(value):
        raise _Outcome([f"{TODO} {name}: not done yet — your function returned {value!r}. "
                        "Did you forget `return`?"])
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise _wrong(name, case, what, value, f"return {what}.") from None
    if not np.isfinite(number):
        raise _wrong(name, case, what, value, "the result is not a finite number.")
    return number


# --- lesson 00: states ----------------------------------------------------------------------


def check_state_index(fn: Callable[[int, int, int, int], int]) -> Verdict:
    """Check ``state_index(row, col, rows, cols)``: the state number ``row * cols + col``.

    Catches the row and column swapped, and multiplying by the number of rows.
    """
    name = "state_index"

    def body():
        for row, col, rows, cols in [(3, 0, 5, 5), (0, 3, 5, 5), (2, 1, 3, 7), (4, 6, 5, 7)]:
            case = f"row={row}, col={col} in a {rows} × {cols} grid (rows × cols)"
            got = _number(name, case, _call(name, fn, case, row, col, rows, cols), "a whole number")
            expected = row * cols + col
            if got != expected:
                hint = _diagnose(got, {
                    "you swapped row and column: the state is row * cols + col, so 'A3' "
                    "(column A = 0, row 3) is 3 * cols + 0.": col * cols + row,
                    "multiply the row by the number of *columns* (cells per row), not rows.":
                        row * rows + col,
                    "you swapped row and column and used the wrong size.": col * rows + row,
                }, "count the cells before this one: `row` full rows of `cols` cells, then `col` more.")
                raise _wrong(name, case, expected, got, hint)
        return ["'A3' is state 15 in the 5 × 5 crawler grid."]

    return _report(name, body, "00")


def check_gait(actions, world, start: str = "A3", better_than: float = 0.0, *,
               lesson: str = "00") -> Verdict:
    """Check a list of actions that should walk a forward gait from ``start``.

    The actions must be possible moves, must come back to ``start`` (a gait is a
    cycle the robot can repeat for ever) and must earn more than ``better_than``
    per step in ``world``'s expected reward table (a GridWorld or CrawlerSim).
    """
    name = "gait"
    grid = as_gridworld(world)

    def body():
        if _is_stub_value(actions):
            raise _Outcome([f"{TODO} {name}: not done yet — set `my_gait` to a list of actions, "
                            "e.g. [cl.Action.RIGHT, cl.Action.DOWN, ...]."])
        try:
            moves = [_as_action(a) for a in actions]
        except ValueError as error:
            raise _Outcome([f"{FAIL} {name}: {error}"]) from None
        if not moves:
            raise _Outcome([f"{FAIL} {name}: the list is empty; a gait needs at least two moves."])
        s = grid.state_index(start)
        cells, total = [grid.label(s)], 0.0
        rewards = grid.expected_rewards
        for i, a in enumerate(moves):
            if not grid.valid[s, a]:
                raise _Outcome([
                    f"{FAIL} {name}: move {i + 1} ({Action(a).name}) is not possible in "
                    f"{grid.label(s)}: a joint is at its limit.",
                    f"  walked so far: {' → '.join(cells)}",
                    "  hint: UP lowers the row number (row 0 = arm up), DOWN raises it; "
                    "LEFT lowers the column letter, RIGHT raises it."])
            total += rewards[s, a]
            s = int(grid.successor[s, a])
            cells.append(grid.label(s))
        walk = " → ".join(cells)
        per_step = total / len(moves)
        if cells[-1] != start:
            raise _Outcome([f"{FAIL} {name}: the walk does not come back to {start}, so the robot "
                            "cannot repeat it.",
                            f"  walked: {walk}",
                            "  hint: add moves that lead back to where you started (as many DOWN "
                            "as UP, as many RIGHT as LEFT)."])
        if per_step <= better_than:
            what = "does not move the robot forward" if per_step <= 0 else \
                f"earns no more than {better_than:g} per step"
            raise _Outcome([f"{FAIL} {name}: this cycle {what}.",
                            f"  walked: {walk}",
                            f"  reward per step: {per_step:.2f} (expected more than {better_than:g})",
                            "  hint: the body moves when the arm pulls while the tip is on the "
                            "ground, and the arm should travel back through the air."])
        return [f"walked: {walk}", f"reward per step: {per_step:.2f}"]

    return _report(name, body, lesson, design=True)


def _as_action(a) -> int:
    if isinstance(a, str):
        if a.strip().upper() not in Action.__members__:
            raise ValueError(f"{a!r} is not an action: use UP, DOWN, LEFT or RIGHT")
        return int(Action[a.strip().upper()])
    if isinstance(a, (int, np.integer)) and not isinstance(a, bool) and 0 <= int(a) < 4:
        return int(a)
    raise ValueError(f"{a!r} is not an action: use cl.Action.UP, DOWN, LEFT or RIGHT (0–3)")


# --- lesson 01: a model of the rewards -----------------------------------------------------


# --- lesson 02: value iteration -------------------------------------------------------------


def _bellman_case():
    """A small 2 × 3 world: rewards, successors and possible moves as the lesson passes them."""
    rows, cols = 2, 3
    n = rows * cols
    r, c = np.divmod(np.arange(n), cols)
    to_r, to_c = r[:, None] + ACTION_DELTAS[:, 0], c[:, None] + ACTION_DELTAS[:, 1]
    valid = (to_r >= 0) & (to_r < rows) & (to_c >= 0) & (to_c < cols)
    successor = np.where(valid, to_r * cols + to_c, np.arange(n)[:, None])
    rewards = np.array([[0, 1, 0, -1], [0, 2, -2, 0], [0, -3, 1, 0],
                        [-1, 0, 0, 4], [-2, 0, 3, -1], [1, 0, -4, 0]], dtype=float)
    rewards = np.where(valid, rewards, 0.0)
    V = np.array([1.0, 5.0, -2.0, 0.5, 3.0, 8.0])  # state 5 is worth most: staying there would tempt
    return V, rewards, successor, valid


def _sweep(V, rewards, successor, valid, gamma, *, op=np.max, use_valid=True, next_v=True):
    Q = rewards + gamma * (V[successor] if next_v else V[:, None])
    if use_valid:
        Q = np.where(valid, Q, -np.inf if op is np.max else np.inf)
        return op(Q, axis=1) if op is not np.mean else np.nanmean(np.where(valid, Q, np.nan), axis=1)
    return op(Q, axis=1)


def _in_place_sweep(V, rewards, successor, valid, gamma):
    V = V.copy()
    for s in range(len(V)):
        V[s] = max(rewards[s, a] + gamma * V[successor[s, a]] for a in range(4) if valid[s, a])
    return V


def check_bellman_sweep(fn: Callable) -> Verdict:
    """Check ``bellman_sweep(V, rewards, successor, valid, gamma) -> new V``.

    One sweep of value iteration: for every state ``s``,
    ``new_V[s] = max over possible a of rewards[s, a] + gamma * V[successor[s, a]]``.
    Catches a fixed or missing γ, ``min``/``mean`` instead of ``max``, impossible
    moves counted, ``V[s]`` instead of ``V[s']`` and returning the Q-values instead
    of V. An in-place sweep (Gauss–Seidel: each new value is used at once by the
    states after it, Sutton & Barto §4.1) is correct too, and is named as such.
    """
    name = "bellman_sweep"

    def body():
        in_place = False
        for gamma in (0.5, 0.0, 0.9):
            V, rewards, successor, valid = _bellman_case()
            V_before = V.copy()
            case = f"the 2 × 3 world of the check, gamma={gamma}, V={_fmt(V)}"
            got = _call(name, fn, case, V, rewards.copy(), successor.copy(), valid.copy(), gamma)
            if _is_stub_value(got):
                raise _Outcome([f"{TODO} {name}: not done yet — your function returned {got!r}. "
                                "Did you forget `return new_V`?"])
            got = np.asarray(got, dtype=float)
            expected = _sweep(V_before, rewards, successor, valid, gamma)
            if got.shape == rewards.shape:
                raise _wrong(name, case, expected, got,
                             "you returned one value per (state, action): that is Q. V(s) is the "
                             "best of them: take the max over the possible actions of each state.")
            if got.shape != expected.shape:
                raise _wrong(name, case, f"an array of shape {expected.shape}", got,
                             "return one new value per state.")
            if not np.allclose(got, expected) and \
                    np.allclose(got, _in_place_sweep(V_before, rewards, successor, valid, gamma)):
                in_place = True
                continue
            if not np.allclose(got, expected):
                hint = _diagnose(got, {
                    "you used gamma = 0.9 whatever gamma was passed: use the `gamma` argument.":
                        _sweep(V_before, rewards, successor, valid, 0.9),
                    "the future is not discounted: multiply V(s') by gamma.":
                        _sweep(V_before, rewards, successor, valid, 1.0),
                    "you discounted twice (gamma²): multiply V(s') by gamma once.":
                        _sweep(V_before, rewards, successor, valid, gamma ** 2),
                    "you took the worst action (min): V(s) is the value of the *best* action.":
                        _sweep(V_before, rewards, successor, valid, gamma, op=np.min),
                    "you averaged over the actions: value iteration takes the best one (max).":
                        _sweep(V_before, rewards, successor, valid, gamma, op=np.mean),
                    "you let the robot take impossible moves (a joint at its limit): use only "
                    "actions with valid[s, a] True.":
                        _sweep(V_before, rewards, successor, valid, gamma, use_valid=False),
                    "you used V of the *current* state: the future value is V[successor[s, a]], "
                    "the state the move leads to.":
                        _sweep(V_before, rewards, successor, valid, gamma, next_v=False),
                    "you left out the reward: Q(s, a) = rewards[s, a] + gamma * V(s').":
                        _sweep(V_before, np.zeros_like(rewards), successor, valid, gamma),
                }, "for each state: for each possible action, reward plus gamma times the value "
                   "of the next state; keep the largest.")
                raise _wrong(name, case, expected, got, hint)
            if not np.array_equal(V, V_before):
                if np.allclose(V, _in_place_sweep(V_before, rewards, successor, valid, gamma)):
                    in_place = True          # an in-place sweep may well write into V
                    continue
                raise _wrong(name, case, "V unchanged (a new array returned)", V,
                             "don't change the V you were given: make a new array for the new values "
                             "(or, for an in-place sweep, overwrite V[s] state by state as you go).")
        notes = ["new V(s) = max over possible a of [ R(s, a) + γ · V(s') ]."]
        if in_place:
            notes.append("yours is an in-place (Gauss–Seidel) sweep: each new value is used at once "
                         "by the states after it. That is correct too (Sutton & Barto §4.1), and it "
                         "often needs fewer sweeps — the next cells count them.")
        return notes

    return _report(name, body, "02")


def check_smallest_gamma(gamma, world, best=None, step: float = 0.05, start="A0") -> Verdict:
    """Check the student's answer to "the smallest γ (on a grid of ``step``) whose greedy gait,
    followed from ``start``, is the best gait of ``world``"."""
    from crawlerlib.learning.evaluation import best_gait, greedy_cycle
    from crawlerlib.learning.planning import value_iteration

    name = "smallest gamma"
    best = best_gait(world) if best is None else best

    def finds_best(g: float) -> bool:
        _, Q = value_iteration(world, gamma=g)
        return np.isclose(greedy_cycle(Q, world, start=start).reward_per_step, best.reward_per_step)

    grid = np.round(np.arange(0.0, 1.0 - 1e-9, step), 10)
    good = [g for g in grid if finds_best(g)]
    answer = min(good) if good else None

    def body():
        if _is_stub_value(gamma):
            raise _Outcome([f"{TODO} {name}: not done yet — set `smallest_gamma` to your answer."])
        g = _number(name, "your answer", gamma)
        if not 0 <= g < 1:
            raise _wrong(name, "your answer", "a discount factor in [0, 1)", g,
                         "γ is between 0 (only the next reward counts) and 1 (all rewards count).")
        if answer is None:
            return ["(no γ below 1 finds the best gait here)"]
        if np.isclose(g, answer):
            return [f"γ = {answer:g} is the smallest γ whose greedy gait is the best gait, {best}."]
        if g > answer:
            hint = f"γ = {g:g} finds the best gait, but a smaller γ does too: try lower values."
        else:
            gait = greedy_cycle(value_iteration(world, g)[1], world, start=start)
            hint = (f"with γ = {g:g} the greedy gait is {gait};"
                    " the robot is still too near-sighted: try higher values.")
        raise _wrong(name, f"γ on a grid of {step:g}", answer, g, hint)

    return _report(name, body, "02")


def _cycle_value(rewards, gamma, *, repeat=True, offset=0):
    n = len(rewards)
    once = sum(gamma ** (i + offset) * r for i, r in enumerate(rewards))
    return once / (1 - gamma ** n) if repeat else once


def check_cycle_value(fn: Callable) -> Verdict:
    """Check ``cycle_value(rewards, gamma) -> V``: the discounted value of walking a cycle for ever.

    ``rewards`` are the rewards of one round, in order, starting now: the value is
    ``Σ_k γ^k r_(k mod n)`` = ``(Σ_i γ^i r_i) / (1 − γⁿ)``. Catches one round only (the
    robot repeats the cycle), no discount, ``γ^(i+1)`` instead of ``γ^i``, and the
    approximation ``ρ / (1 − γ)`` (ρ the mean reward per step), which is exact only
    when every reward is the same.
    """
    name = "cycle_value"
    cases = [([17.0, 20.0, -6.0, -8.0], 0.9), ([10.0, -15.0], 0.5), ([5.0], 0.0), ([-8.0, 19.0], 0.5),
             ([4.0, 4.0], 0.99)]

    def body():
        for rewards, gamma in cases:
            case = f"rewards of one round = {rewards}, gamma = {gamma:g}"
            got = _number(name, case, _call(name, fn, case, list(rewards), gamma))
            want = _cycle_value(rewards, gamma)
            if not np.isclose(got, want, rtol=1e-6, atol=1e-6):
                mean = float(np.mean(rewards))
                hint = _diagnose(got, {
                    "that is ρ / (1 − γ), with ρ the mean reward per step: a good approximation when "
                    "γ is close to 1, but the exact value counts the first moves more than the later "
                    "ones. Add up γ^k · r for the moves in order.": mean / (1 - gamma),
                    "that is the value of one round only; the robot repeats the cycle for ever. Each "
                    "round is worth γⁿ times the one before (n moves per round): a geometric series.":
                        _cycle_value(rewards, gamma, repeat=False),
                    "the first reward counts fully (γ⁰ = 1): use γ^k for the k-th move, k = 0, 1, …":
                        _cycle_value(rewards, gamma, offset=1),
                    "the rewards must be discounted: multiply the k-th by γ^k.":
                        sum(rewards) / (1 - gamma) if gamma < 1 else float("nan"),
                    "divide one round's discounted sum by (1 − γⁿ), not by (1 − γ): a round has n moves.":
                        _cycle_value(rewards, gamma, repeat=False) / (1 - gamma),
                }, "V = Σ over k ≥ 0 of γ^k · r_(k mod n): one round's Σ γ^i r_i, divided by (1 − γⁿ).")
                raise _wrong(name, case, want, got, hint, secret=True)
        return ["V = (Σ_i γ^i r_i) / (1 − γⁿ): for γ close to 1 about ρ / (1 − γ)."]

    return _report(name, body, "02")


# --- lesson 03: Q-learning ------------------------------------------------------------------


def _q_case():
    Q = np.array([[0.0, 1.0, 2.0, -1.0],
                  [4.0, -2.0, 6.0, 3.0],
                  [0.5, 0.0, -1.0, 2.0]])
    return Q


def _td_variants(Q, s, a, r, s2, alpha, gamma):
    """(new Q[s, a], δ) of the right update and of the classic wrong ones, by hint."""
    def new(delta, step=alpha):
        return Q[s, a] + step * delta

    right = r + gamma * Q[s2].max() - Q[s, a]
    return right, {
        "your TD error has the wrong sign: δ = r + γ·max Q(s', ·) − Q(s, a) (target minus "
        "old value), so Q moves *towards* the target.": new(-right),
        "you used gamma = 0.9 whatever gamma was passed: use the `gamma` argument.":
            new(r + 0.9 * Q[s2].max() - Q[s, a]),
        "the future is not discounted: multiply max Q(s', ·) by gamma.":
            new(r + Q[s2].max() - Q[s, a]),
        "you forgot the learning rate: Q(s, a) ← Q(s, a) + α·δ.": new(right, 1.0),
        "you used Q(s', a), the same action in the next state; Q-learning uses the best "
        "action there: max over a' of Q(s', a').": new(r + gamma * Q[s2, a] - Q[s, a]),
        "you used the values of the current state s; the target looks one step ahead, at "
        "the next state s'.": new(r + gamma * Q[s].max() - Q[s, a]),
        "you took the worst next action (min): Q-learning's target uses the max.":
            new(r + gamma * Q[s2].min() - Q[s, a]),
        "you left out the reward: the target is r + γ·max Q(s', ·).":
            new(gamma * Q[s2].max() - Q[s, a]),
        "you replaced Q(s, a) by α times the target: add α·δ to the old value instead.":
            alpha * (r + gamma * Q[s2].max()),
    }


def check_td_update(fn: Callable) -> Verdict:
    """Check ``q_update(Q, s, a, r, s_next, alpha, gamma) -> td_error``.

    The paper's Algorithm 1: ``δ = r + γ max_a' Q[s', a'] − Q[s, a]``, then
    ``Q[s, a] += α δ`` in place (``Q`` is a numpy array ``(S, 4)``). Catches a TD
    error with the wrong sign, a fixed or missing γ, a missing α, ``Q[s', a]``
    or ``Q[s]`` instead of ``max Q[s']``, and updates that are not in place or
    change other entries.
    """
    name = "q_update"
    cases = [(0, 2, 1.0, 1, 0.5, 0.9), (1, 0, -2.5, 2, 0.1, 0.5), (2, 3, 3.0, 1, 0.3, 0.0),
             (1, 2, 0.0, 0, 1.0, 0.8)]

    def body():
        for s, a, r, s2, alpha, gamma in cases:
            Q = _q_case()
            before = Q.copy()
            case = (f"Q[s={s}] = {_fmt(before[s])}, a={a}, r={r:g}, Q[s'={s2}] = {_fmt(before[s2])}, "
                    f"alpha={alpha:g}, gamma={gamma:g}")
            returned = _call(name, fn, case, Q, s, a, r, s2, alpha, gamma)
            right, variants = _td_variants(before, s, a, r, s2, alpha, gamma)
            expected = before[s, a] + alpha * right
            if np.array_equal(Q, before) and not np.isclose(expected, before[s, a]):
                raise _wrong(name, case, f"Q[{s}, {a}] = {expected:.4g}", f"Q unchanged (Q[{s}, {a}] = "
                             f"{before[s, a]:.4g})", "change the table in place: Q[s, a] += alpha * "
                             "td_error (assigning to a new variable does not change Q).", secret=True)
            changed = np.argwhere(~np.isclose(Q, before))
            others = [tuple(int(i) for i in ij) for ij in changed if tuple(ij) != (s, a)]
            if others:
                raise _wrong(name, case, f"only Q[{s}, {a}] changes", f"also changed {others}",
                             "a Q-learning step updates only the entry of the state and action "
                             "just taken.")
            if not np.isclose(Q[s, a], expected):
                hint = _diagnose(Q[s, a], variants, "new Q(s, a) = Q(s, a) + α · (r + γ · max_a' "
                                 "Q(s', a') − Q(s, a)).")
                raise _wrong(name, case, f"Q[{s}, {a}] = {expected:.4g}", f"Q[{s}, {a}] = {Q[s, a]:.4g}",
                             hint, secret=True)
            delta = _number(name, case, returned, "the TD error δ (a number)")
            if not np.isclose(delta, right):
                hint = ("your δ has the wrong sign: target − old value." if np.isclose(delta, -right)
                        else "return δ = r + γ·max Q(s', ·) − Q(s, a), computed *before* the update."
                        if not np.isclose(delta, r + gamma * before[s2].max() - expected)
                        else "you computed δ after changing Q(s, a): compute it first, then update.")
                raise _wrong(name, case, f"δ = {right:.4g}", f"{delta:.4g}", hint, secret=True)
        return ["δ = r + γ·max_a' Q(s', a') − Q(s, a);  Q(s, a) ← Q(s, a) + α·δ."]

    return _report(name, body, "03")


def check_sarsa_update(fn: Callable) -> Verdict:
    """Check ``sarsa_update(Q, s, a, r, s_next, a_next, alpha, gamma) -> td_error``.

    SARSA's target uses the action actually taken next: ``r + γ Q[s', a']``.
    Catches Q-learning's ``max`` (the most common mix-up), a wrong sign, a
    fixed or missing γ and a missing α.
    """
    name = "sarsa_update"
    cases = [(0, 2, 1.0, 1, 3, 0.5, 0.9), (1, 0, -2.0, 2, 1, 0.1, 0.5), (2, 3, 3.0, 1, 1, 0.3, 0.0)]

    def body():
        for s, a, r, s2, a2, alpha, gamma in cases:
            Q = _q_case()
            before = Q.copy()
            case = (f"Q[s={s}, a={a}] = {before[s, a]:g}, r={r:g}, s'={s2}, a'={a2}, "
                    f"Q[s'] = {_fmt(before[s2])}, alpha={alpha:g}, gamma={gamma:g}")
            returned = _call(name, fn, case, Q, s, a, r, s2, a2, alpha, gamma)
            right = r + gamma * before[s2, a2] - before[s, a]
            expected = before[s, a] + alpha * right
            if np.array_equal(Q, before):
                raise _wrong(name, case, f"Q[{s}, {a}] = {expected:.4g}", "Q unchanged",
                             "change the table in place: Q[s, a] += alpha * td_error.", secret=True)
            if not np.isclose(Q[s, a], expected):
                old = before[s, a]
                hint = _diagnose(Q[s, a], {
                    "that is Q-learning's target (max over the next actions). SARSA uses the "
                    "action the agent really takes next: Q(s', a').":
                        old + alpha * (r + gamma * before[s2].max() - old),
                    "your TD error has the wrong sign: target minus old value.": old - alpha * right,
                    "you used gamma = 0.9 whatever gamma was passed.":
                        old + alpha * (r + 0.9 * before[s2, a2] - old),
                    "the future is not discounted: multiply Q(s', a') by gamma.":
                        old + alpha * (r + before[s2, a2] - old),
                    "you forgot the learning rate α.": old + right,
                    "you used Q(s', a), the old action; use a', the next action.":
                        old + alpha * (r + gamma * before[s2, a] - old),
                }, "new Q(s, a) = Q(s, a) + α · (r + γ · Q(s', a') − Q(s, a)).")
                raise _wrong(name, case, f"Q[{s}, {a}] = {expected:.4g}", f"Q[{s}, {a}] = {Q[s, a]:.4g}",
                             hint, secret=True)
            delta = _number(name, case, returned, "the TD error δ (a number)")
            if not np.isclose(delta, right):
                raise _wrong(name, case, f"δ = {right:.4g}", f"{delta:.4g}",
                             "return δ = r + γ·Q(s', a') − Q(s, a), computed before the update.", secret=True)
        return ["δ = r + γ·Q(s', a') − Q(s, a), with a' the action actually taken next."]

    return _report(name, body, "06")


# --- lesson 04: exploration -----------------------------------------------------------------


def _frequencies(name, fn, q, epsilon, n, seed, case):
    rng = np.random.default_rng(seed)
    counts = np.zeros(len(q))
    for _ in range(n):
        action = _call(name, fn, case, q.copy(), epsilon, rng)
        if _is_stub_value(action):
            raise _Outcome([f"{TODO} {name}: not done yet — your function returned {action!r}. "
                            "Did you forget `return`?"])
        if not isinstance(action, (int, np.integer)) or isinstance(action, bool) \
                or not 0 <= int(action) < len(q):
            raise _wrong(name, case, f"an action number 0–{len(q) - 1}", action,
                         "return the index of the chosen action (np.argmax gives the best one; "
                         "rng.integers(len(q_values)) a random one).")
        counts[int(action)] += 1
    return counts / n


def check_epsilon_greedy(fn: Callable) -> Verdict:
    """Check ``epsilon_greedy(q_values, epsilon, rng) -> action``.

    With probability ε a uniformly random action, otherwise a best one. Measured
    over many draws with ε = 0, 0.2 and 1 (seeded, so the verdict is
    reproducible). Catches the inverted comparison (exploring with probability
    1 − ε), always-random and never-random choices, argmin, exploring only among
    the non-best actions, and not using the ``rng`` passed in.
    """
    name = "epsilon_greedy"
    q = np.array([1.0, 3.0, 2.0, 0.0])
    n = 2000

    def expect(eps):
        return 1 - eps + eps / len(q)

    def body():
        seen = {eps: _frequencies(name, fn, q, eps, n, seed=7,
                                  case=f"q_values={_fmt(q)}, epsilon={eps:g}, {n} draws")
                for eps in (0.0, 0.2, 1.0)}
        p_best = {eps: freq[1] for eps, freq in seen.items()}
        for eps, freq in seen.items():
            case = f"q_values={_fmt(q)} (best action 1), epsilon={eps:g}, {n} draws"
            want = expect(eps)
            if abs(p_best[eps] - want) > 0.04:
                if all(abs(p_best[e] - expect(1 - e)) <= 0.04 for e in seen):
                    hint = ("your comparison is the wrong way round: you explore with probability "
                            "1 − ε. Explore when rng.random() < epsilon.")
                elif all(abs(f - 0.25) <= 0.04 for fr in seen.values() for f in fr):
                    hint = ("your agent always acts at random, whatever ε is: choose the best action "
                            "(np.argmax) unless you explore.")
                elif all(p > 0.96 for p in p_best.values()):
                    hint = ("your agent never explores: with probability ε pick a random action "
                            "(rng.integers(len(q_values))).")
                elif freq[3] > 0.5:
                    hint = "you picked the *lowest* value (argmin): the greedy action is np.argmax."
                elif abs(p_best[eps] - (1 - eps)) <= 0.04:
                    hint = ("when you explore, choose among *all* actions (the best one too), "
                            "uniformly: rng.integers(len(q_values)).")
                else:
                    hint = "explore with probability ε (a uniformly random action), else take the best."
                raise _wrong(name, case, f"the best action {want:.0%} of the time",
                             f"{p_best[eps]:.0%}  (all actions: {', '.join(f'{f:.0%}' for f in freq)})",
                             hint)
            if eps == 1.0 and any(abs(f - 0.25) > 0.04 for f in freq):
                raise _wrong(name, case, "every action 25% of the time", _fmt(freq),
                             "a random action must be uniform over all actions.")
        again = _frequencies(name, fn, q, 0.2, 200, seed=11, case="the same seed twice")
        twice = _frequencies(name, fn, q, 0.2, 200, seed=11, case="the same seed twice")
        if not np.array_equal(again, twice):
            raise _Outcome([f"{FAIL} {name}: two runs with the same rng gave different choices.",
                            "  hint: draw every random number from the `rng` you are given "
                            "(rng.random(), rng.integers(...)), not np.random or random, so runs "
                            "are reproducible."])
        notes = [f"best action chosen {seen[0.2][1]:.0%} of the time with ε = 0.2 "
                 f"(expected 1 − ε + ε/4 = {expect(0.2):.0%})."]
        ties = _frequencies(name, fn, np.zeros(4), 0.0, 200, seed=3, case="ties")
        if ties.max() == 1.0:
            notes.append("note: when values tie you always take the first; the library picks one "
                         "of the tied actions at random, so an all-zero Q-table does not always "
                         "mean UP.")
        return notes

    return _report(name, body, "04")


def check_softmax(fn: Callable) -> Verdict:
    """Check ``softmax_probabilities(q_values, temperature) -> probabilities``.

    ``P(a) = exp(Q(a) / T) / Σ_b exp(Q(b) / T)``. Catches multiplying by T,
    ignoring T, not normalising, and overflow on large values (subtract the
    maximum first).
    """
    name = "softmax_probabilities"

    def right(q, t):
        z = np.exp((q - q.max()) / t)
        return z / z.sum()

    def body():
        cases = [(np.array([1.0, 2.0, 3.0, 0.0]), 1.0), (np.array([1.0, 2.0, 3.0, 0.0]), 0.5),
                 (np.array([1.0, 2.0, 3.0, 0.0]), 10.0), (np.array([1000.0, 1001.0, 999.0, 0.0]), 1.0)]
        for q, t in cases:
            case = f"q_values={_fmt(q)}, temperature={t:g}"
            got = _call(name, fn, case, q.copy(), t)
            if _is_stub_value(got):
                raise _Outcome([f"{TODO} {name}: not done yet — your function returned {got!r}. "
                                "Did you forget `return`?"])
            got = np.asarray(got, dtype=float)
            want = right(q, t)
            if got.shape != want.shape:
                raise _wrong(name, case, f"{len(q)} probabilities", got,
                             "return one probability per action (an array), not the chosen action.")
            if not np.all(np.isfinite(got)):
                raise _wrong(name, case, want, got, "exp(1000) overflows: subtract the largest value "
                             "from every value before exp (it cancels out in the division).")
            if not np.allclose(got, want, atol=1e-6):
                with np.errstate(over="ignore", invalid="ignore"):
                    hint = _diagnose(got, {
                        "divide the values by the temperature (you multiplied).": right(q * t * t, t),
                        "you ignored the temperature: use exp(Q / T).": right(q, 1.0),
                        "the probabilities must add up to 1: divide by their sum.":
                            np.exp((q - q.max()) / t),
                        "you normalised the values, not exp of them: P(a) ∝ exp(Q(a) / T).":
                            q / q.sum() if q.sum() else q,
                    }, "P(a) = exp(Q(a)/T) / sum over b of exp(Q(b)/T).")
                raise _wrong(name, case, want, got, hint)
        return ["a low temperature is nearly greedy, a high one nearly random."]

    return _report(name, body, "04")


# --- lesson 05: the robot -------------------------------------------------------------------


def check_greedy_action(fn: Callable) -> Verdict:
    """Check ``greedy_action(q_values, mask) -> action``: the best *possible* action.

    ``mask[a]`` is 1 when the move is possible. Catches ignoring the mask (the
    robot would try a move beyond a joint's limit) and returning the position
    within the possible actions instead of the action number.
    """
    name = "greedy_action"
    cases = [(np.array([5.0, 1.0, 3.0, 2.0]), np.array([0, 1, 1, 1])),
             (np.array([0.0, 9.0, 2.0, 4.0]), np.array([1, 0, 0, 1])),
             (np.array([-1.0, -3.0, -2.0, -0.5]), np.array([0, 1, 1, 0])),
             (np.array([1.0, 0.0, 0.0, 2.0]), np.array([1, 1, 1, 1]))]

    def body():
        for q, mask in cases:
            case = f"q_values={_fmt(q)}, mask={mask.tolist()}"
            got = _call(name, fn, case, q.copy(), mask.copy())
            if _is_stub_value(got):
                raise _Outcome([f"{TODO} {name}: not done yet — your function returned {got!r}. "
                                "Did you forget `return`?"])
            want = int(np.flatnonzero(mask)[np.argmax(q[mask == 1])])
            try:
                got_int = int(got)
            except (TypeError, ValueError):
                raise _wrong(name, case, want, got, "return an action number 0–3.") from None
            if got_int != want:
                if got_int == int(np.argmax(q)):
                    hint = ("that move is not possible here (mask 0): a joint is at its limit. "
                            "Choose the best among the actions with mask 1.")
                elif got_int == int(np.argmax(q[mask == 1])):
                    hint = ("np.argmax(q_values[mask == 1]) counts only the possible actions, so it "
                            "gives a position in that shorter list; turn it back into an action "
                            "number (np.flatnonzero(mask) lists them), or set impossible values to "
                            "-inf first.")
                else:
                    hint = "among the actions with mask 1, return the one with the highest value."
                raise _wrong(name, case, f"{want} ({Action(want).name})", got, hint, secret=True)
        return ["the robot never tries a move beyond a joint's limit."]

    return _report(name, body, "05")


def check_parse_reply(fn: Callable) -> Verdict:
    """Check ``parse_reply(frame) -> (x, y, reward)`` for the robot's 5-byte reply.

    A reply is ``[type][length = 3][x][y][reward]``: ``x`` the column, ``y`` the
    row, and the reward a *signed* byte (0xFA is −6). Catches reading the reward
    as unsigned, swapping x and y, and reading from the wrong position.
    """
    name = "parse_reply"
    cases = [(bytes([0x1B, 3, 1, 3, 17]), (1, 3, 17)),
             (bytes([0x1B, 3, 2, 4, 0xFA]), (2, 4, -6)),
             (bytes([0x1E, 3, 4, 0, 0x00]), (4, 0, 0)),
             (bytes([0x1B, 3, 0, 2, 0x80]), (0, 2, -128)),
             (bytes([0x1B, 3, 3, 1, 0x7F]), (3, 1, 127))]

    def body():
        for frame, want in cases:
            case = "frame = bytes([" + ", ".join(f"0x{b:02X}" for b in frame) + "])"
            got = _call(name, fn, case, frame)
            if _is_stub_value(got):
                raise _Outcome([f"{TODO} {name}: not done yet — your function returned {got!r}. "
                                "Did you forget `return x, y, reward`?"])
            try:
                x, y, reward = (int(v) for v in got)
            except (TypeError, ValueError):
                raise _wrong(name, case, want, got, "return three numbers: x, y, reward.") from None
            if (x, y, reward) != want:
                if (x, y) == want[:2] and reward == frame[4] and frame[4] >= 0x80:
                    hint = ("the reward is a *signed* byte: values from 0x80 up are negative "
                            "(0xFA is −6). Subtract 256 from values ≥ 128, or use "
                            "int.from_bytes(frame[4:5], 'big', signed=True).")
                elif (x, y, reward) == (frame[1], frame[2], frame[3]):
                    hint = ("frame[0] is the type and frame[1] the length (3); the data start at "
                            "frame[2].")
                elif (y, x) == want[:2]:
                    hint = "x is the column (frame[2]) and y the row (frame[3]): you swapped them."
                else:
                    hint = "x = frame[2], y = frame[3], reward = frame[4] as a signed byte."
                raise _wrong(name, case, want, (x, y, reward), hint)
        return ["a reward byte 0xFA is −6 ticks: the robot was pushed back."]

    return _report(name, body, "05")


# --- lesson 07: features -------------------------------------------------------------------


def check_linear_value(fn: Callable) -> Verdict:
    """Check ``linear_value(weights, active, action) -> Q(s, a)`` for tile coding.

    ``weights`` is ``(actions, features)``; ``active`` lists the indices of the
    features that are on (value 1) in state ``s``. ``Q(s, a)`` is the sum of the
    action's weights of the active features. Catches summing all features,
    indexing ``weights[active, action]``, averaging instead of summing, and
    using another action's row.
    """
    import numpy as np

    name = "linear_value"
    weights = np.arange(24, dtype=float).reshape(3, 8) / 4 - 2.0
    cases = [(np.array([0, 3, 5]), 0), (np.array([1, 2, 7]), 2), (np.array([6]), 1),
             (np.array([0, 1, 2, 3]), 1)]

    def body():
        for active, action in cases:
            case = (f"weights = np.arange(24).reshape(3, 8) / 4 - 2 (3 actions × 8 features), "
                    f"active = {active.tolist()}, action = {action}")
            got = _call(name, fn, case, weights.copy(), active.copy(), action)
            got = _number(name, case, got)
            want = float(weights[action, active].sum())
            if not np.isclose(got, want):
                hint = _diagnose(got, {
                    "you added up *all* the action's weights; only the active features count "
                    "(the others are 0): weights[action, active].sum().":
                        weights[action].sum(),
                    "you averaged: Q(s, a) is the *sum* of the active weights (each feature is 1).":
                        weights[action, active].mean(),
                    "rows are actions and columns features: weights[action, active], not "
                    "weights[active, action].":
                        weights[np.clip(active, 0, 2), action % 8].sum(),
                    "you summed the active weights of every action: use only row `action`.":
                        weights[:, active].sum(),
                }, "Q(s, a) = Σ over the active features i of weights[a, i].")
                raise _wrong(name, case, want, got, hint)
        return ["Q(s, a) = w_a · φ(s): with tile coding, a sum of one weight per tiling."]

    return _report(name, body, "07")


# --- a question with an answer --------------------------------------------------------------


def check_answer(answer, expected, *, name: str = "answer", choices=None, hints=None,
                 lesson: str = "00") -> Verdict:
    """Check a short answer (a number, a word, a choice) against ``expected``.

    Args:
        answer: what the student wrote.
        expected: the right answer; numbers compare with a small tolerance,
            strings ignoring case and surrounding spaces.
        name: what the question is called in the feedback.
        choices: the allowed answers (the feedback lists them for a wrong one).
        hints: optional ``{wrong_answer: hint}`` for the expected wrong answers.
    """
    def normal(x):
        return x.strip().lower() if isinstance(x, str) else x

    def body():
        if _is_stub_value(answer):
            raise _Outcome([f"{TODO} {name}: not done yet — replace the `...` with your answer."])
        got, want = normal(answer), normal(expected)
        if isinstance(want, (int, float)) and not isinstance(want, bool):
            ok = isinstance(got, (int, float, np.number)) and np.isclose(float(got), want)
        else:
            ok = got == want
        if not ok:
            allowed = f" (one of {', '.join(map(repr, choices))})" if choices else ""
            hint = (hints or {}).get(got, "look again at the output above.")
            raise _wrong(name, "your answer" + allowed, expected, answer, hint, secret=True)
        return []

    return _report(name, body, lesson)
