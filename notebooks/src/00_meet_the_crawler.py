"""Lesson 00 source (percent format): built into notebooks/solutions/00_meet_the_crawler.ipynb."""

# %% [markdown]
# # Lesson 00 — Meet the crawler
#
# **Time:** about 30 minutes (states: 5, actions and the reward: 5, the human trainer: 10,
# a gait: 10).
#
# **You will**
# - meet the crawling robot: a body on wheels that pulls itself along with a two-joint arm;
# - learn its **states** (the arm's 25 poses), its **actions** (move one joint by one
#   position) and its **reward** (how far the body moved);
# - drive it by hand, as the *human trainer*, and find a gait that walks forward.
#
# This is the robot of the paper *"The Crawler, a class room demonstrator for
# reinforcement learning"* (Tokic, Ertel and Fessler). In the next lessons it will learn
# to walk by itself. Everything here runs on a simulated robot; lesson 05 moves to a
# (virtual or real) one. Run the cells from top to bottom (Shift + Enter).

# %%
import crawlerlib as cl

sim = cl.CrawlerSim()
state, info = sim.reset(seed=0)
cl.lessons.robot_picture(sim)

# %% [markdown]
# ## 1. States: the arm's poses
#
# The arm has two joints, each with 5 positions. The upper arm's position is the **row**
# (0 = arm up … 4 = arm down); the forearm's is the **column** (A = stretched forward …
# E = folded back). So a state is a cell of a 5 × 5 grid, named like a spreadsheet cell:
# `"A3"` is column A, row 3. The robot starts in A0.
#
# The learning algorithms number the cells 0 … 24, row by row: A0 = 0, B0 = 1, … E0 = 4,
# A1 = 5, and so on.

# %%
print(sim.rows, "rows ×", sim.cols, "columns =", sim.n_states, "states")
print("the robot is in state", state, "=", sim.label(state))
print("A3 is state", sim.state_index("A3"), "and state 17 is", sim.label(17))

# %% [markdown]
# ### Exercise 1 — cell to state number
#
# Write `state_index(row, col, rows, cols)`, the state number of the cell in `row` and
# `col` of a grid with `rows` rows and `cols` columns, numbered row by row as above.
# (Other lessons use bigger grids, so don't assume 5 × 5.)

# %% tags=["exercise"]
def state_index(row, col, rows, cols):
    ### BEGIN SOLUTION
    return row * cols + col
    ### END SOLUTION

# %%
cl.lessons.check_state_index(state_index)

# %% [markdown]
# ## 2. Actions: one joint, one position
#
# There are four actions, always numbered the same way: `UP = 0`, `DOWN = 1`,
# `LEFT = 2`, `RIGHT = 3`. UP and DOWN move the upper arm (UP lowers the row number),
# LEFT and RIGHT move the forearm. A joint at its limit cannot go further: in row 0 the
# arm cannot go UP.

# %%
for cell in ("A0", "C2", "E4"):
    print(cell, "possible moves:", [a.name for a in sim.valid_actions(cell)])

# %% [markdown]
# ## 3. The reward: how far the body moved
#
# An encoder on the wheel axle measures how far the body rolled during a move, in ticks
# (1 tick = 1 mm). Forward is positive, backward negative. That distance is the
# **reward** — the only thing the robot is told about what we want.
#
# `sim.step(action)` makes one move and returns five things, as every Gymnasium
# environment does: the new state, the reward, whether the episode ended (the crawler
# never ends: it is a *continuing* task), whether it was cut off, and some extra `info`.

# %%
for action in (cl.Action.DOWN, cl.Action.DOWN, cl.Action.DOWN, cl.Action.DOWN, cl.Action.RIGHT):
    state, reward, terminated, truncated, info = sim.step(action)
    print(f"{action.name:<5} → {sim.label(state)}   reward {reward:>4g}   "
          f"tip on the ground: {bool(sim.contact[sim.cell(state)])}")

# %% [markdown]
# With the arm in the air nothing happens (reward 0). Pressing the tip onto the ground
# pushes the body forward, and once the tip is on the ground, folding the forearm back
# drags the body along.

# %%
cl.lessons.robot_picture(sim)

# %% [markdown]
# ## 4. You are the human trainer
#
# In the paper's lab the first thing students do is drive the robot by hand. A
# `HumanTrainer` is a policy whose actions come from you: `push` queues moves, and an
# `Experiment` carries them out. Here are twelve moves: down to the ground, then a few
# strokes.

# %%
moves = ["DOWN", "DOWN", "DOWN", "DOWN", "RIGHT", "UP", "LEFT", "DOWN", "RIGHT", "UP",
         "LEFT", "DOWN"]
trainer = cl.HumanTrainer()
for move in moves:
    trainer.push(move)
run = cl.Experiment(cl.Agent(trainer), cl.CrawlerSim(), steps=12, seed=0)
history = run.run()
for s, a, r in zip(history.state, history.action, history.reward):
    print(f"{sim.label(s)} {cl.Action(a).name:<5} reward {r:>4g}")
print("total:", sum(history.reward), "ticks in", len(history), "moves")
cycle = history.rewards[4:8]
print(f"the repeated cycle A4 → B4 → B3 → A3 → A4: {' + '.join(f'({r:g})' for r in cycle)} = "
      f"{cycle.sum():g} ticks in 4 moves, {cycle.mean():.2f} ticks per step")

# %% [markdown]
# After the four moves down, the same four moves repeat: A4 → B4 → B3 → A3 → A4 — a
# stroke on the ground (A4 → B4), lifting the arm (B4 → B3), moving the forearm forward
# (B3 → A3) and pressing the tip down again (A3 → A4). Read each move's reward above:
# which ones push the body forward, which pull it back? The last line adds up one cycle.
#
# In the dashboard you can do the same with buttons (or the arrow keys and W A S D while
# the mouse pointer is over the robot) — it draws the robot as it moves and fills in the
# rewards it sees. Choose the *Human trainer* tab and press the arrows. Learning is off
# here: this lesson only looks at the rewards. (The dashboard comes alive when you run the notebook; here it makes
# the same twelve moves so that the notebook shows something.)

# %% tags=["nbval-ignore-output"]
dashboard = cl.ui.LearningDashboard(cl.CrawlerSim(), policy="Human trainer", seed=0)
dashboard.set_learning(False)
for move in moves:
    dashboard.push(move)
dashboard

# %% [markdown]
# ## 5. A gait
#
# A **gait** is a cycle of moves the robot repeats for ever: it ends in the cell where it
# started. A good gait earns a high **reward per step** (the total of one cycle divided by
# the number of moves). Pushing the body forward only works with the tip on the ground;
# and to push again, the arm has to get back — through the air if it can, because
# dragging it back on the ground pushes the body back as far as it went forward.
#
# ### Exercise 2 — find a forward gait
#
# Choose a start cell and a list of moves that comes back to it and earns **more per
# step than the cycle above**. Try things out with the dashboard or `sim.step(...)`
# first. Hint: the rewards differ from cell to cell (`cl.lessons.reward_table(sim)` shows
# them all — or wait for lesson 01); a short cycle can be a good one.

# %% tags=["exercise"]
### BEGIN SOLUTION: my_start, my_gait = "A0", ...
my_start = "A3"
my_gait = [cl.Action.DOWN, cl.Action.UP]
### END SOLUTION

# %%
cl.lessons.check_gait(my_gait, sim, start=my_start, better_than=round(cycle.mean(), 2))

# %% [markdown]
# Here is the best gait of the simulated robot, found by a planning algorithm you will
# write yourself in lesson 02, and the robot walking it once (the drawings show the
# distance the body has travelled):

# %%
best = cl.best_gait(sim)
print(best)
walker = cl.CrawlerSim(start=best.cells[0])
walker.reset(seed=0)
moves = [cl.lessons.move_between(walker, here, there)
         for here, there in zip(best.cells, best.cells[1:] + best.cells[:1])]
cl.lessons.filmstrip(walker, moves, columns=4, width=260)

# %% [markdown]
# ## What you have seen
#
# - **State**: the arm's pose, a cell of a 5 × 5 grid (`"A3"`, state number `row * 5 + col`).
# - **Action**: one joint moves by one position — UP, DOWN, LEFT, RIGHT — if it can.
# - **Reward**: the distance the body moved, in encoder ticks.
# - A **gait** is a cycle of moves; its quality is the reward per step.
#
# Finding a good gait by hand takes thinking. Next lesson you write down what you know
# about the rewards as a *model*; after that the robot learns the gait by itself.
