"""Lesson 02 source (percent format): built into notebooks/solutions/02_value_iteration.ipynb."""

# %% [markdown]
# # Lesson 02 — Value iteration: planning the best gait
#
# **Time:** about 60 minutes.
#
# **You will**
# - write one *Bellman sweep* yourself and check it;
# - watch value iteration sweep by sweep until the values settle;
# - read the greedy policy off the values, and the gait it walks;
# - see how the discount factor γ makes the robot near-sighted or far-sighted, and find
#   the smallest γ that still finds the best gait.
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
# Two loops (over states, over the four actions) are fine. Compute every new value from
# the *old* `V` — don't change `V` while you sweep.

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
# With γ = 0.5 the robot grabs the +10 of D4 → E4 and pays −15 to come back: a
# *near-sighted* gait that walks **backwards** (−2.5 ticks per step). Getting back to the
# good stroke in row 3 costs a few negative moves first, and a near-sighted robot never
# thinks that far ahead. With γ = 0.9 it does.
#
# ### Exercise 2 — how far-sighted must the robot be?
#
# Find the **smallest** γ among 0, 0.05, 0.10, …, 0.95 whose greedy gait (from A0) is the
# best gait. Use `cl.value_iteration`, `cl.greedy_cycle(Q, world, start="A0")` and compare
# its `reward_per_step` with `best.reward_per_step`. Store the answer in `smallest_gamma`.

# %% tags=["exercise"]
best = cl.best_gait(world)
### BEGIN SOLUTION: smallest_gamma = ...
smallest_gamma = None
for i in range(20):
    gamma = i / 20
    V, Q = cl.value_iteration(world, gamma=gamma)
    if cl.greedy_cycle(Q, world, start="A0").reward_per_step >= best.reward_per_step - 1e-9:
        smallest_gamma = gamma
        break
### END SOLUTION

# %%
cl.lessons.check_smallest_gamma(smallest_gamma, world)

# %% [markdown]
# ## What you have seen
#
# - A model (the reward table) is enough to **plan**: value iteration needs no robot.
# - One sweep applies the Bellman equation to every cell; sweeps repeat until the values
#   stop changing, and the greedy policy of the values is the best gait.
# - γ is not a detail: too small a γ plans a gait that walks backwards.
#
# But the plan is only as good as the model. In lesson 03 the robot learns from its own
# experience instead, without any table — by Q-learning.
