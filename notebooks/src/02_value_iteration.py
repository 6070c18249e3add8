"""Lesson 02 source (percent format): built into notebooks/solutions/02_value_iteration.ipynb."""

# %% [markdown]
# # Lesson 02 — Value iteration: planning the best gait
#
# **Time:** about 45 minutes (one sweep: 15, sweep after sweep: 5, values to a gait: 5,
# the value of a gait: 10, near- and far-sighted robots: 10).
#
# **You will**
# - write one *Bellman sweep* yourself and check it;
# - watch value iteration sweep by sweep until the values settle;
# - read the greedy policy off the values, and the gait it walks;
# - compare sweeps that use the old values with sweeps that use each new value at once;
# - write the value of walking a gait for ever, relate it to the gait's reward per step
#   ρ and to ρ / (1 − γ), and explain why a near-sighted robot settles where it does.
#
# In lesson 01 you built a *model* of the robot's rewards: a table with a reward for
# every move. With a model you do not have to try anything on the robot: you can
# **plan**. This lesson plans on the table recorded from the paper's real robot.

# %%
import crawlerlib as cl

world = cl.recorded_robot()
print(cl.lessons.reward_table(world))

# %% [markdown]
# ## 1. What is a cell worth?
#
# The robot never stops: crawling is a *continuing* task. So we cannot just add up all
# future rewards — the sum would grow for ever. Instead a reward `k` steps ahead counts
# `γ^k` times (0 ≤ γ < 1). The **value** `V(s)` of a cell is the discounted sum of the
# rewards the robot collects from there if it always moves as well as it can.
#
# The best move from `s` earns its reward `R(s, a)` and lands in the next cell `s'`, worth
# `V(s')` from then on. That gives the **Bellman optimality equation**:
#
# $$V(s) = \max_{a \text{ possible in } s} \big[ R(s, a) + \gamma \, V(s') \big]$$
#
# *Value iteration* turns the equation into an update: start with `V = 0` everywhere and
# apply the right-hand side to every cell at once — one **sweep** — again and again.
#
# The model gives us, for every state (cell) `s` and action `a`: the reward, the next
# state, and whether the move is possible at all (a joint at its limit cannot move).

# %%
model = world.model()
rewards = model.rewards          # (25, 4): R(s, a)
successor = model.successor()    # (25, 4): the next state s'
valid = model.valid              # (25, 4): True if the move is possible

s = world.state_index("A3")
for a in cl.Action:
    print(f"A3 {a.name:<5}  possible={valid[s, a]!s:<5}  reward={rewards[s, a]:>5g}  "
          f"next={world.label(successor[s, a])}")

# %% [markdown]
# ### Exercise 1 — one Bellman sweep
#
# Write `bellman_sweep(V, rewards, successor, valid, gamma)`. It gets the old values `V`
# (one number per state) and returns a **new** array: for every state `s`, the best over
# the *possible* actions of `rewards[s, a] + gamma * V[successor[s, a]]`.
#
# Two loops (over states, over the four actions) are fine. You may compute every new
# value from the *old* `V` (a new array), or overwrite `V[s]` as you go, so that later
# states already see the new values — both are value iteration; the check says which
# one you wrote.

# %% tags=["exercise"]
def bellman_sweep(V, rewards, successor, valid, gamma):
    ### BEGIN SOLUTION
    new_V = [0.0] * len(V)
    for s in range(len(V)):
        new_V[s] = max(rewards[s, a] + gamma * V[successor[s, a]]
                       for a in range(4) if valid[s, a])
    return new_V
    ### END SOLUTION

# %%
cl.lessons.check_bellman_sweep(bellman_sweep)

# %% [markdown]
# The two kinds of sweep are called *Jacobi* (all from the old values) and *Gauss–Seidel*
# (in place; Sutton & Barto §4.1). Which needs fewer sweeps until no value changes by more
# than 10⁻⁶ on the robot's table? Predict, then count:

# %%
def count_sweeps(sweep, gamma=0.9, theta=1e-6, limit=1000):
    V = [0.0] * world.n_states
    for n in range(1, limit + 1):
        new_V = sweep(list(V), rewards, successor, valid, gamma)
        change = max(abs(a - b) for a, b in zip(new_V, V))
        V = list(new_V)
        if change < theta:
            return n
    return limit


def jacobi(V, rewards, successor, valid, gamma):
    return [max(rewards[s, a] + gamma * V[successor[s, a]] for a in range(4) if valid[s, a])
            for s in range(len(V))]


def gauss_seidel(V, rewards, successor, valid, gamma):
    for s in range(len(V)):
        V[s] = max(rewards[s, a] + gamma * V[successor[s, a]] for a in range(4) if valid[s, a])
    return V


for name, sweep in (("Jacobi (old values)", jacobi), ("Gauss–Seidel (in place)", gauss_seidel),
                    ("yours", bellman_sweep)):
    try:
        print(f"{name:<24} {count_sweeps(sweep):>4} sweeps")
    except Exception as error:  # yours may not be written yet, or may raise
        print(f"{name:<24} (could not count: {type(error).__name__})")

# %% [markdown]
# ## 2. Sweep after sweep
#
# The library has the same update, vectorised: `cl.value_iteration_sweeps(world, gamma)`
# gives one sweep after another. After the first sweep `V(s)` is the best *single* reward
# from `s`; after the second it looks two moves ahead; and so on. The **residual** is the
# largest change of any value in that sweep.

# %%
sweeps = cl.value_iteration_sweeps(world, gamma=0.9)
for _ in range(3):
    sweep = next(sweeps)
    print(f"after sweep {sweep.index} (largest change {sweep.residual:.2f}):")
    print(cl.lessons.value_grid(sweep.V, world.rows, world.cols))

# %% [markdown]
# The stepper does the same one click at a time: *sweep* for one sweep, *play* to keep
# going, and a γ slider to start again with another discount. It draws the values, the
# greedy arrows, the largest change per sweep and the gait the arrows walk. (It comes
# alive when you run the notebook; here it has done three sweeps.)

# %% tags=["nbval-ignore-output"]
stepper = cl.ui.ValueIterationStepper(world, gamma=0.9)
stepper.run(3)
stepper

# %% [markdown]
# The values grow, because every sweep adds another discounted step of reward, but
# each change is smaller than the last one: the updates shrink by (at least) a factor γ
# per sweep. `cl.value_iteration` sweeps until no value changes by more than `theta`
# (and gives up, with a warning, after `max_sweeps` — it never loops for ever).

# %%
history = []
V, Q = cl.value_iteration(world, gamma=0.9, theta=1e-6, history=history)
for sweep in history:
    if sweep.index in (1, 10, 50, 100) or sweep is history[-1]:
        print(f"sweep {sweep.index:>3}: largest change {sweep.residual:.2e}")
print(cl.lessons.value_grid(V, world.rows, world.cols))

# %% [markdown]
# ## 3. From values to a gait
#
# `Q[s, a] = R(s, a) + γ V(s')` is the value of *first* doing `a`, then moving well. The
# **greedy policy** takes the action with the highest `Q` in every cell. Followed from the
# start cell A0, it ends in a cycle the robot repeats for ever: its **gait**. Brackets mark
# the cells of the gait.

# %%
gait = cl.greedy_cycle(Q, world, start="A0")
print(cl.lessons.policy_grid(Q, world, cycle=gait))
print("greedy gait:", gait)
print("best gait:  ", cl.best_gait(world))

# %% [markdown]
# As a picture: the values as colours, the greedy moves as arrows.

# %%
ax = cl.plots.value_map(V, world, Q=Q)

# %% [markdown]
# The greedy policy from the values is the best gait of the table: A3 → B3 → B4 → A4,
# 5.75 ticks per step — the gait the paper's robot learned. Here it is in the reward table
# (the `*` cells): right along row 3 with the tip on the ground (+17), down to push (+20),
# then back left (−6) and up (−8) to reach forward again.

# %%
print(cl.lessons.reward_table(world, cycle=gait))

# %% [markdown]
# ## 4. Near-sighted and far-sighted robots
#
# γ says how much the future counts. With γ = 0 only the next reward matters; with γ
# close to 1 the robot is willing to pay now (lift the arm, reach forward) for a better
# stroke later. Plan with several values of γ and compare the gaits:

# %%
for gamma in (0.0, 0.5, 0.8, 0.9, 0.95):
    V, Q = cl.value_iteration(world, gamma=gamma)
    print(f"gamma = {gamma:<4}  {cl.greedy_cycle(Q, world, start='A0')}")

# %% [markdown]
# The gaits differ, and so do their values. How are the two connected?
#
# ### Exercise 2 — the value of a gait
#
# A robot that walks a cycle for ever collects its rewards r₀, r₁, …, r₍ₙ₋₁₎ over and
# over, the k-th move discounted by γᵏ. Write `cycle_value(rewards, gamma)`: `rewards` is
# the list of one round's rewards, in order, starting now; return the discounted sum of
# walking it for ever. (An infinite sum — but each round is worth a fixed fraction of the
# round before. Which fraction?)

# %% tags=["exercise"]
def cycle_value(rewards, gamma):
    ### BEGIN SOLUTION
    one_round = sum(gamma ** i * r for i, r in enumerate(rewards))
    return one_round / (1 - gamma ** len(rewards))
    ### END SOLUTION

# %%
value_ok = cl.lessons.check_cycle_value(cycle_value)

# %% [markdown]
# Now compare the exact value of a gait with ρ / (1 − γ), where ρ is the gait's reward
# per step. Two gaits from D4: the best gait (reached from D4 by two moves left and one up
# — they cost reward first) and the near-sighted D4 → E4 → D4:

# %%
if not value_ok:   # yours is not right yet: the library's value iteration gives the same numbers
    def cycle_value(rewards, gamma):
        return (sum(gamma ** i * r for i, r in enumerate(rewards))) / (1 - gamma ** len(rewards))


def moves_of(cells):
    return [rewards[world.state_index(a), cl.lessons.move_between(world, a, b)]
            for a, b in zip(cells, cells[1:] + cells[:1])]


best = cl.best_gait(world)
near = ["D4", "E4"]
to_best = [("D4", "C4"), ("C4", "B4"), ("B4", "A4")]      # then A4 → A3 starts the best gait
path = [rewards[world.state_index(a), cl.lessons.move_between(world, a, b)] for a, b in to_best]
start = best.cells.index("A4")
best_from_a4 = moves_of(best.cells[start:] + best.cells[:start])
print(f"best gait: ρ = {best.reward_per_step:.2f}; D4 → E4 → D4: ρ = {cl.lessons.cycle_reward(world, near):.2f}")
print(f"the path D4 → C4 → B4 → A4 earns {', '.join(f'{r:g}' for r in path)} before the best gait starts")
print(f"{'γ':>5} | {'D4 ⇄ E4':>8} | {'ρ/(1−γ)':>8} | {'path + best gait':>16} | {'ρ/(1−γ)':>8}")
for gamma in (0.5, 0.8, 0.9, 0.99):
    near_v = cycle_value(moves_of(near), gamma)
    far_v = sum(gamma ** i * r for i, r in enumerate(path)) + gamma ** len(path) * cycle_value(best_from_a4, gamma)
    print(f"{gamma:>5} | {near_v:>8.1f} | {cl.lessons.cycle_reward(world, near) / (1 - gamma):>8.1f} | "
          f"{far_v:>16.1f} | {best.reward_per_step / (1 - gamma):>8.1f}")

# %% [markdown]
# ### Exercise 3 — why does a near-sighted robot settle where it does?
#
# Read the table. Which sentence explains why value iteration with γ = 0.5 plans
# D4 → E4 → D4, although it walks backwards?
#
# - (a) With γ = 0.5 the values are about ρ / (1 − γ), and D4 ⇄ E4 has the larger ρ.
# - (b) With γ = 0.5 the value of a path is decided by its first few moves (γᵏ shrinks
#   fast): D4 ⇄ E4 earns +10 at once, while the path to the best gait starts with moves
#   that cost reward; the best gait's higher ρ only wins when γ is close to 1, where the
#   value is about ρ / (1 − γ).
# - (c) Value iteration has not converged at γ = 0.5.

# %% tags=["exercise"]
### BEGIN SOLUTION: near_sighted_because = ...
near_sighted_because = "b"
### END SOLUTION

# %%
cl.lessons.check_answer(near_sighted_because, "b", name="why near-sighted", lesson="02",
                        choices=["a", "b", "c"],
                        hints={"a": "compare the ρ of the two gaits printed above: which one is larger? "
                                    "And does the table say V ≈ ρ / (1 − γ) at γ = 0.5?",
                               "c": "value iteration converges for every γ < 1 (the changes shrink by "
                                    "a factor γ per sweep); the plan at γ = 0.5 is its true answer."})

# %% [markdown]
# A value is a discounted sum, so it weighs the moves in front of the robot most. Only as
# γ → 1 does the value of walking a gait approach ρ / (1 − γ), where only the reward per
# step counts (Sutton & Barto §10.3: the average-reward view of a continuing task). A
# near-sighted robot settles in the cycle whose *first* rewards are best from where it is.

# %% [markdown]
# ## What you have seen
#
# - A model (the reward table) is enough to **plan**: value iteration needs no robot.
# - One sweep applies the Bellman equation to every cell; sweeps repeat until the values
#   stop changing, and the greedy policy of the values is the best gait.
# - Both kinds of sweep converge; the in-place one uses new values at once.
# - A gait's value is a discounted sum that approaches ρ / (1 − γ) only as γ → 1; with a
#   small γ the first moves decide, and the robot plans a near-sighted gait — here one
#   that walks backwards.
#
# But the plan is only as good as the model. In lesson 03 the robot learns from its own
# experience instead, without any table — by Q-learning.
