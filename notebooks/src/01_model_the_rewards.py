"""Lesson 01 source (percent format): built into notebooks/solutions/01_model_the_rewards.ipynb."""

# %% [markdown]
# # Lesson 01 — Model the rewards
#
# **Time:** about 45 minutes (exercise 1: 20, the contact map and the measured tables:
# 10, the recorded robot and exercise 2: 10, the simulator as a model: 5).
#
# **You will**
# - predict, from how the robot moves, which moves push it forward and which pull it back,
#   and write the prediction down as a *reward model* (in code or in the grid-world editor);
# - have it judged the way a model should be: by the gait it plans, walked on the robot;
# - see where the tip touches the ground, and measure the simulator's reward table;
# - meet the table recorded from the paper's real robot, and explain why a gait's
#   *reward per step* is what decides how far it walks.
#
# Before a robot can learn, somebody has to say what "good" means. For the crawler that is
# easy to say — *move forward* — and the encoder measures it: the reward of a move is the
# distance the body rolled during that move, in encoder ticks. But which moves earn what?

# %%
import crawlerlib as cl

sim = cl.CrawlerSim()
print(sim.rows, "×", sim.cols, "cells; the arm starts in", sim.label(sim.state))

# %% [markdown]
# ## 1. Predict: which moves push the robot forward?
#
# Rows are the upper arm's positions (row 0 = arm up, row 4 = arm down), columns the
# forearm's (A = stretched forward, E = folded back). UP and DOWN move the upper arm one
# row, LEFT and RIGHT the forearm one column. Think of the tip of the arm: where is it in
# the air, where on the ground? What happens to the body when the tip is on the ground
# and the forearm folds back — or stretches forward? When the arm presses down onto the
# ground, or lifts off it?
#
# ### Exercise 1 — your reward model
#
# Write your prediction down as a **reward model**: a 5 × 5 `GridWorld` whose reward for
# each (cell, move) is your guess, in ticks (a good stroke is worth 10–20). You don't need
# exact numbers — the signs and rough sizes matter. Set rewards in code with
# `my_model.set_reward("B3", "RIGHT", 20)` (two loops over rows and columns save typing;
# `cl.cell_label(row, col)` gives a cell's name), or click a cell in the editor and type
# its four numbers (Up / Left / Right / Down). Both change the same `my_model`.
#
# The check below the editor **plans** on your model — it finds the best gait *your* table
# promises — and then walks that gait on the paper's real robot (its recorded table). It
# passes when that gait earns at least 90 % of the robot's best gait, and it names the
# classic mistakes it sees. Change your model (in code or in the editor) and run the check
# again: each try tells you a little more.

# %% tags=["exercise", "nbval-ignore-output"]
my_model = cl.GridWorld(5, 5)
### BEGIN SOLUTION: pass  # your code: my_model.set_reward(cell, action, reward), ...
for row in range(5):
    for col in range(5):
        cell = cl.cell_label(row, col)
        if row >= 3:                                  # the tip is on the ground
            my_model.set_reward(cell, "RIGHT", 15)    # fold back: pulls the body forward
            my_model.set_reward(cell, "LEFT", -10)    # stretch along the ground: pushes it back
            my_model.set_reward(cell, "UP", -5 - 5 * col)  # lift off: it rolls back, more so
            #                                           when the forearm is folded back
        if row == 3:
            my_model.set_reward(cell, "DOWN", 20)     # press the tip in: the body moves forward
        if row == 2:
            my_model.set_reward(cell, "DOWN", 10)     # touch down
### END SOLUTION
editor = cl.ui.RewardEditor(my_model, simple=True)
editor

# %%
cl.lessons.check_reward_model(my_model)

# %% [markdown] tags=["solution"]
# *For the teacher:* this reference model is reasoned from the robot's motion, not copied
# from the table: the tip is on the ground in rows 3–4; folding the forearm back there is
# the stroke; lifting off costs more the further the forearm is folded back. It plans
# A3 → A4 → A3 (press down, lift), which earns 5.50 per step on the robot: within 5 % of
# the best gait's 5.75, so it passes. Models that reward lifting, forget the touch-down,
# reward only strokes, swap LEFT and RIGHT or flip every sign are each named by the check.
# A good discussion point: signs are not enough — the relative sizes decide the gait.

# %% [markdown]
# ## 2. Why these moves? Where the tip touches the ground
#
# A move can only push the body when the tip of the arm is **on the ground** — with the
# tip in the air the arm just waves. The simulator knows where the tip touches:

# %%
for row in range(sim.rows):
    print(row, " ".join("ground" if sim.contact[row, col] else "  air "
                        for col in range(sim.cols)))

# %% [markdown]
# Think about one stroke. The tip is planted on the ground; the forearm folds back
# (RIGHT, towards column E). The tip cannot slide, so the **body** is pulled forward over
# it — like pulling yourself along a table edge with your fingers. Folding it the other
# way (LEFT) pushes the body back. Pressing the upper arm DOWN onto the ground pushes the
# body forward, and lifting it off (UP) lets it roll back; moving the arm *through the
# air* earns nothing. How much a move earns also depends on the grip: a tip pulled
# towards the body grips, a tip pushed away slides a little — which is why the same
# stroke backwards does not cost exactly what it earned forwards.

# %% [markdown]
# ## 3. Measure the simulator's table
#
# Now let the robot tell us. For every cell and every possible move: put the arm in that
# cell, make the move, read the encoder. A real encoder is noisy, so the simulator adds
# sensor noise (`noise=1.0` tick, seeded so this notebook always shows the same numbers).

# %%
noisy = cl.CrawlerSim(noise=1.0, seed=1)
measured = cl.GridWorld(5, 5)
for s in range(noisy.n_states):
    for a in noisy.valid_actions(s):
        noisy.reset(options={"start": s})
        _, reward, *_ = noisy.step(a)
        measured.set_reward(s, a, round(reward))
print(cl.lessons.reward_table(measured))

# %% [markdown]
# Compare with your model. Which moves earn most and which cost most, in this table?

# %%
moves = [(measured.expected_rewards[s, a], measured.label(s), cl.Action(a).name)
         for s in range(measured.n_states) for a in measured.valid_actions(s)]
moves.sort()
print("costs most: ", ", ".join(f"{cell} {move} {r:g}" for r, cell, move in moves[:4]))
print("earns most: ", ", ".join(f"{cell} {move} {r:+g}" for r, cell, move in moves[-4:][::-1]))
small = sum(abs(r) <= 2 for r, *_ in moves)
print(f"{small} of the {len(moves)} possible moves read within ±2 ticks of 0")
planned = cl.best_gait(my_model)
print(f"your model's gait walked on this table: "
      f"{cl.lessons.cycle_reward(measured, planned.cells):.2f} per step "
      f"(this table's best gait: {cl.best_gait(measured).reward_per_step:.2f})")

# %% [markdown]
# The moves that read within a tick or two of zero are mostly moves in the air, and their
# small numbers are sensor noise — one reading per move is not much.

# %% [markdown]
# ## 4. The robot fills in its own table
#
# The Teachingbox did this measuring while the robot moved: after every action it wrote
# the observed reward into the editor cell it came from. Let a robot wander at random
# for 600 steps and watch its table fill in (pale numbers: not observed yet).

# %% tags=["nbval-ignore-output"]
live = cl.ui.RewardEditor(cl.GridWorld(5, 5), live=True)
wander = cl.Experiment(cl.Agent(cl.RandomPolicy(seed=0)), cl.CrawlerSim(noise=1.0, seed=2),
                       steps=600, progress=True)
live.watch(wander)
wander.run()
live

# %%
seen = live.observed[measured.valid].mean()
print(f"after {len(wander.history)} random steps {seen:.0%} of the possible moves were observed")

# %% [markdown]
# ## 5. Meet the real robot
#
# The paper's robot was measured the same way. `cl.recorded_robot()` is the table the
# Teachingbox editor showed after the hardware robot had tried every move (the paper's
# Fig. 5). The `*` marks its best gait.

# %%
real = cl.recorded_robot()
real_best = cl.best_gait(real)
print(cl.lessons.reward_table(real, cycle=real_best))
print("best gait of the real robot:", real_best)

# %% [markdown]
# The same table as the Teachingbox editor drew it (the paper's Fig. 5), with the best
# gait drawn on top:

# %%
cl.lessons.table_picture(real, gaits={"best": real_best},
                         text="<the recorded robot's reward table with its best gait>")

# %% [markdown]
# ### Exercise 2 — what makes a gait good?
#
# A gait is a cycle of moves the robot repeats for as long as it walks. Here are three
# cycles of the real robot, with what one round of each earns and how many moves a
# round takes:

# %%
cycles = {"a": ["A2", "A3", "B3", "C3", "D3", "E3", "E2", "D2", "C2", "B2"],
          "b": ["A3", "B3", "B4", "A4"],
          "c": ["A3", "A4"]}
for letter, cells in cycles.items():
    per_round = cl.lessons.cycle_reward(real, cells) * len(cells)
    print(f"({letter}) {' → '.join(cells + cells[:1]):<58} one round: {per_round:>4.0f} ticks "
          f"in {len(cells):>2} moves")

# %% [markdown]
# The lab's robot has 300 moves (about 30 seconds). **Predict** which cycle takes it
# farthest in those 300 moves, and be ready to say why; then set `farthest` to its letter.
# (Run the cell after the check to see the distances.)

# %% tags=["exercise"]
### BEGIN SOLUTION: farthest = ...
farthest = "b"
### END SOLUTION

# %%
cl.lessons.check_answer(farthest, "b", name="the farthest cycle", lesson="01", choices=["a", "b", "c"],
                        hints={"a": "(a) earns the most in one round, but a round takes 10 moves: how "
                                    "many rounds fit in 300 moves? Compare what each cycle earns "
                                    "*per move*.",
                               "c": "(c) repeats most often, 150 rounds in 300 moves, but each round "
                                    "earns little. Compare what each cycle earns *per move*."})

# %%
for letter, cells in cycles.items():
    per_step = cl.lessons.cycle_reward(real, cells)
    print(f"({letter}) {per_step:.2f} ticks per move: {300 * per_step:>5.0f} ticks in 300 moves")

# %% [markdown]
# A robot walks a cycle over and over, so in *N* moves it earns *N* times the cycle's
# **reward per step** (the round's total divided by its number of moves). That mean, not
# the total of one round, says how fast a gait walks — and it is what the rest of the
# course calls "the best gait": the cycle with the highest reward per step. A long round
# that earns a lot is slow if it takes many moves; a short one repeats often but may earn
# little each time.

# %% [markdown]
# ## 6. The simulator is a model too
#
# The simulator's table is not the real robot's: its geometry and its ground are a guess,
# as your model was. Does the simulator's best gait work on the real robot?

# %%
sim_best = cl.best_gait(sim)
print("simulator's best gait:", sim_best)
print(f"the same cells walked on the real robot: {cl.lessons.cycle_reward(real, sim_best.cells):.2f}"
      " per step (nan: not a cycle of possible moves there)")
print(f"the real robot's best gait:             {real_best.reward_per_step:.2f} per step")

# %%
walked = cl.lessons.cycle_reward(real, sim_best.cells)
print("on the real robot the simulator's gait walks",
      "forwards" if walked > 0 else "backwards" if walked < 0 else "nowhere",
      f"at {walked / real_best.reward_per_step:.0%} of the real robot's best gait")

# %% [markdown]
# A gait planned on a model is only as good as the model: where the simulator's table
# differs from the robot's, its best gait may earn less on the robot, or even walk
# backwards. Lesson 05 meets this *reality gap* again, on the robot, and fits the
# simulator to the robot's table to narrow it.

# %% [markdown]
# ## What you have seen
#
# - The reward of a move is the distance the body moved; only moves with the tip on the
#   ground earn anything, and the same stroke backwards costs reward.
# - A reward model can be written down by thinking, measured by trying every move, or
#   filled in by the robot as it goes — measurements are noisy.
# - A model is good enough when the gait planned on it works on the robot; a gait is as
#   good as its reward per step, because the robot repeats it. Next lesson:
#   how to *plan* that gait — value iteration.
