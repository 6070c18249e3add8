"""Lesson 01 source (percent format): built into notebooks/solutions/01_model_the_rewards.ipynb."""

# %% [markdown]
# # Lesson 01 — Model the rewards
#
# **Time:** about 45 minutes.
#
# **You will**
# - predict, from how the robot moves, which moves push it forward and which pull it back;
# - write your prediction down as a *reward model* in the grid-world editor;
# - measure the simulated robot's real reward table and compare it with your model;
# - meet the table recorded from the paper's real robot, and see that a model is good
#   when the gait it plans works on the robot.
#
# Before a robot can learn, somebody has to say what "good" means. For the crawler that is
# easy to say — *move forward* — and the encoder measures it: the reward of a move is the
# distance the body rolled during that move, in encoder ticks. But which moves earn what?

# %%
import crawlerlib as cl

sim = cl.CrawlerSim()
print(sim.rows, "×", sim.cols, "cells; the arm starts in", sim.label(sim.state))

# %% [markdown]
# ## 1. Where does the arm touch the ground?
#
# Rows are the upper arm's positions (row 0 = arm up, row 4 = arm down), columns the
# forearm's (A = stretched forward, E = folded back). A move can only push the body when
# the tip of the arm is **on the ground** — with the tip in the air the arm just waves.
# The simulator knows where the tip touches:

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
# air* earns nothing.
#
# ### Exercise 1 — your reward model
#
# Build your model of the robot's rewards: a 5 × 5 `GridWorld` whose reward for each
# (cell, move) is your guess, in ticks (a good stroke is worth 10–20). You don't need
# exact numbers — the *signs* and rough sizes matter. Set rewards with
# `my_model.set_reward("B3", "RIGHT", 20)`, or click a cell in the editor below and type
# the four numbers (Up / Left / Right / Down). Both change the same `my_model`.

# %% tags=["exercise"]
my_model = cl.GridWorld(5, 5)
### BEGIN SOLUTION: pass  # your code: my_model.set_reward(cell, action, reward), ...
for row in range(5):
    for col in range(5):
        cell = cl.cell_label(row, col)
        if sim.contact[row, col]:                  # the tip is on the ground here
            my_model.set_reward(cell, "RIGHT", 20)   # fold back: pulls the body forward
            my_model.set_reward(cell, "LEFT", -20)   # stretch: pushes it back
            my_model.set_reward(cell, "DOWN", 20)    # press down: the body moves forward
            my_model.set_reward(cell, "UP", -20)     # lift: the body rolls back
        elif row + 1 < 5 and sim.contact[row + 1, col]:
            my_model.set_reward(cell, "DOWN", 5)     # touching down
### END SOLUTION

# %%
cl.lessons.check_reward_model(my_model, sim)

# %% [markdown]
# The check **plans** on your model — it finds the best gait *your* table promises — and
# then walks that gait on the simulated robot. A model can be wrong in many numbers and
# still be good, if the gait it plans really moves the robot. If yours fails, look at the
# moves the check lists, change your model and run the check again.
#
# %% [markdown] tags=["solution"]
# *For the teacher:* this reference model has the sign of every move right, yet the gait
# it plans is not the best one: it overrates the stroke on the ground (20 instead of 10)
# and underrates pressing the tip down (5 instead of 14–19), so it plans a long walk
# along the ground instead of the short press-and-pull cycle. A good discussion point:
# signs are not enough — the relative sizes decide the gait.

# %% [markdown]
# Here is your model in the editor; click cells to change it. (The editor comes alive
# when you run the notebook.)

# %% tags=["nbval-ignore-output"]
editor = cl.ui.RewardEditor(my_model)
editor

# %% [markdown]
# ## 2. Measure the real table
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
# Compare with your model: the big positive numbers are pressing the tip down (DOWN from
# row 3) and the strokes on the ground (RIGHT in row 4); the negative ones are lifting the
# arm off the ground (UP in row 4) and stretching it along the ground (LEFT in row 4) —
# smaller than the forward stroke, because the tip slides a little when it pushes.
# Everything above is about zero: the arm is in the air, and the small numbers (±1, ±2,
# even a −3) are sensor noise — one reading per move is not much.
# Is your model's best gait good on the *measured* table too?

# %%
cl.lessons.check_reward_model(my_model, measured)

# %% [markdown]
# ## 3. The robot fills in its own table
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
# ## 4. Meet the real robot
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
cl.lessons.Picture(cl.ui.svg.reward_table(real, gaits={"best": real_best}),
                   "<the recorded robot's reward table with its best gait>")

# %% [markdown]
# ### Exercise 2 — reward per step
#
# A gait is judged by its **reward per step**: the total reward of one cycle divided by
# the number of moves in it. Read the four rewards of the gait A3 → B3 → B4 → A4 → A3 off
# the table (A3 RIGHT, B3 DOWN, B4 LEFT, A4 UP) and compute its reward per step.

# %% tags=["exercise"]
### BEGIN SOLUTION: reward_per_step = ...
reward_per_step = (17 + 20 - 6 - 8) / 4
### END SOLUTION

# %%
cl.lessons.check_answer(reward_per_step, 5.75, name="reward per step",
                        hints={23: "23 is the total of one cycle; per step, divide by the 4 moves.",
                               -5.75: "a move that pushes the body back counts negative; "
                                      "check the signs."})

# %% [markdown]
# ## 5. The simulator is a model too
#
# The simulator's table is not the real robot's: its geometry and its ground are a guess,
# as your model was. Does the simulator's best gait work on the real robot?

# %%
sim_best = cl.best_gait(sim)
print("simulator's best gait:", sim_best)
print(f"the same cells walked on the real robot: {cl.lessons.cycle_reward(real, sim_best.cells):.2f}"
      " per step (nan: not a cycle of possible moves there)")
print(f"the real robot's best gait:             {real_best.reward_per_step:.2f} per step")

# %% [markdown]
# It walks **backwards** on the real robot. The simulator's gait presses down in column D
# and lifts the arm in column E; on the real robot lifting from E4 costs 30 ticks and
# stretching in E3 another 18. A gait planned on a model is only as good as the model —
# lesson 05 meets this *reality gap* again, on the robot.

# %% [markdown]
# ## What you have seen
#
# - The reward of a move is the distance the body moved; only moves with the tip on the
#   ground earn anything, and the same stroke backwards costs about as much.
# - A reward model can be written down by thinking, measured by trying every move, or
#   filled in by the robot as it goes — measurements are noisy.
# - A model is good enough when the gait planned on it works on the robot. Next lesson:
#   how to *plan* that gait — value iteration.
