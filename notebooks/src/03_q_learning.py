"""Lesson 03 source (percent format): built into notebooks/solutions/03_q_learning.ipynb."""

# %% [markdown]
# # Lesson 03 — Q-learning: learning without a model
#
# **Time:** about 75 minutes.
#
# **You will**
# - write the Q-learning update (the paper's Algorithm 1) and check it;
# - let the robot learn a gait from its own experience and read what it learned: the
#   reward curve and the Q-value grid;
# - run the experiments of the paper's lab over many seeds: what γ and α do, on the
#   noisy simulator too;
# - see the robot adapt when the ground changes from tar to grass mid-run;
# - save what it learned and use it again.
#
# Value iteration (lesson 02) needed the reward table. A robot on a new floor has no
# table. **Q-learning** learns the value of every move, `Q(s, a)`, from the moves it
# makes — one step at a time.

# %%
import crawlerlib as cl

world = cl.recorded_robot()   # the paper's robot: the table recorded from the hardware
best = cl.best_gait(world)
print("the gait to find:", best)

# %% [markdown]
# ## 1. Algorithm 1: the Q-learning update
#
# After every move the robot knows four things: where it was (`s`), what it did (`a`),
# the reward (`r`) and where it is now (`s'`). Its current guess for the move was
# `Q(s, a)`. A better guess is the reward it just got plus the (discounted) value of the
# best move from where it is now — the **target**. The difference is the
# **temporal-difference error** δ, and the update moves `Q(s, a)` a step α towards the
# target:
#
# $$\delta = r + \gamma \max_{a'} Q(s', a') - Q(s, a) \qquad\qquad Q(s, a) \leftarrow Q(s, a) + \alpha\,\delta$$
#
# α (the *learning rate*, 0 < α ≤ 1) says how far to trust one experience; γ is the
# discount of lesson 02.
#
# ### Exercise 1 — the TD update
#
# Write `q_update(Q, s, a, r, s_next, alpha, gamma)`. `Q` is a numpy array with one row
# of four action values per state (`Q[s, a]`, and `Q[s_next].max()` is the best value
# there). Change `Q[s, a]` in place and return δ.

# %% tags=["exercise"]
def q_update(Q, s, a, r, s_next, alpha, gamma):
    ### BEGIN SOLUTION
    delta = r + gamma * Q[s_next].max() - Q[s, a]
    Q[s, a] += alpha * delta
    return delta
    ### END SOLUTION

# %%
cl.lessons.check_td_update(q_update)

# %% [markdown]
# ## 2. The robot learns
#
# `cl.QLearning` is the library's version of your update (it also knows which moves are
# possible, so `max` skips moves beyond a joint's limit). The rest is the paper's
# Algorithm 2: a Q-table, an ε-greedy policy (mostly the best move so far, a random one
# with probability ε — lesson 04 is about that), an agent that acts, and the learner
# watching every step. The paper's robot learned in one episode of 300 steps; on the
# recorded table we give it 2000 (a little over three minutes of the real robot's servos).

# %% tags=["nbval-ignore-output"]
Q = cl.QTable(world)
policy = cl.EpsilonGreedy(Q, epsilon=0.2, seed=0)
agent = cl.Agent(policy)
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
experiment = cl.Experiment(agent, world, episodes=1, steps=2000, seed=0, progress=True)
history = experiment.run()

# %%
learned = cl.greedy_cycle(Q, world)
print("learned gait:", learned)
print("best gait:   ", best)
print(f"reward per step over the last 200 steps: {history.rewards[-200:].mean():.2f} "
      "(exploring now and then costs a little)")

# %% [markdown]
# The **reward curve** (the paper plots it for the real robot): every grey point is one
# move, the blue line the average of the last 50. It starts at or below zero — the robot
# knows nothing yet, and trying moves on the ground often pushes it back — and climbs
# towards the best gait's 5.75 ticks per step.

# %%
ax = cl.plots.reward_per_step(history.rewards, window=50, best=best.reward_per_step)

# %% [markdown]
# And what it learned, as the Teachingbox showed it (the paper's Q-value figure): four
# values per cell, one per move, green for good and red for bad, with an arrow for the
# greedy move. Follow the arrows from A3.

# %%
ax = cl.plots.q_values(Q, world)

# %% [markdown]
# ## 3. One run is not an experiment
#
# Learning is random: another seed explores differently and may end in another gait.
# `cl.batch_run` runs many independent learners at once (the same update, vectorised),
# so we can ask *how often* something happens. Here: 50 seeds with the settings above.

# %%
runs = cl.batch_run(world, "q_learning", seeds=50, steps=2000, alpha=0.5, gamma=0.9, epsilon=0.2)
print(cl.lessons.sweep_table(runs, show_gait=True))

# %% [markdown]
# Each line: how many runs end with the best gait, how many at least walk forward, the
# mean reward per step of the gaits they end with, and the mean reward they earned in
# their last 100 steps. Most runs learn to walk forward, but not all find the best gait
# in 2000 steps — some settle in a worse cycle. Lesson 04 shows how better exploration
# helps.
#
# ## 4. γ: near-sighted robots learn near-sighted gaits
#
# Lesson 02 planned with γ = 0.5 and got a gait that walks backwards. Does a learning
# robot do the same?

# %%
runs = cl.batch_run(world, "q_learning", seeds=50, steps=2000, alpha=0.5, gamma=[0.5, 0.9],
                    epsilon=0.2)
print(cl.lessons.sweep_table(runs, by="gamma", show_gait=True))

# %% [markdown]
# Yes: with γ = 0.5 no run finds the best gait, whatever it explores; they all end in
# the near-sighted D4 → E4 cycle that value iteration planned for γ = 0.5. γ is part of
# the *question* the robot answers, not just a knob of the learner.
#
# ## 5. α on the noisy simulator
#
# The recorded table gives the same reward for a move every time. A real encoder does
# not: the simulator adds sensor noise (here 5 ticks, as big as some of the rewards).
# Each update then follows a noisy target, and α says how much one noisy reward moves
# the estimate. Four values of α, 100 seeds each, learning from scratch:

# %%
noisy = cl.CrawlerSim(noise=5.0)
runs = cl.batch_run(noisy, "q_learning", seeds=100, steps=2000, alpha=[0.05, 0.2, 0.5, 0.9],
                    gamma=0.9, epsilon=0.2, track_gait=True)
print("the simulator's best gait:", cl.best_gait(noisy))
print(cl.lessons.sweep_table(runs, by="alpha"))

# %% [markdown]
# The last column is the share of all steps at which the greedy policy walked the best
# gait. Too small an α learns too slowly: after 2000 steps most runs have still not found
# the best gait. Too large an α follows every unlucky reading, and the greedy gait keeps
# jumping to worse ones. In between works best — the trade-off students in the paper's
# lab find by moving the α slider.

# %%
ax = cl.plots.parameter_sweep(runs, "alpha", metric="gait", log=True,
                              best=cl.best_gait(noisy).reward_per_step)

# %% [markdown]
# To see the effect of noise alone, start every run from the values value iteration
# planned for the simulator — it walks the best gait from the first step — and let it
# keep learning with noisy rewards (3 ticks). Does it keep the best gait?

# %%
planned = cl.value_iteration(noisy, gamma=0.9)[1]
kept = cl.batch_run(cl.CrawlerSim(noise=3.0), "q_learning", seeds=50, steps=1000,
                    alpha=[0.05, 0.9], gamma=0.9, epsilon=0.1, Q0=planned, track_gait=True)
print(cl.lessons.sweep_table(kept, by="alpha"))

# %% [markdown]
# ## 6. From tar to grass
#
# In the lab the robot is carried from the tar floor onto grass while it learns. On
# grass the tip slips and sinks in, so the old gait earns less — and the best gait is a
# different one. The simulator can change the surface after a number of steps. The
# robot starts with the tar values (it walks the best tar gait) and keeps learning.

# %% tags=["nbval-ignore-output"]
ground = cl.CrawlerSim(noise=1.0, surface_change_at=1000)
Q = cl.QTable(ground)
Q.values[:] = cl.lessons.finite(planned)      # start from the planned tar values
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.1, seed=0))
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
history = cl.Experiment(agent, ground, steps=4000, seed=0, progress=True).run()

# %%
grass = cl.CrawlerSim(surface="grass")
tar_gait = cl.best_gait(cl.CrawlerSim())
print(f"on tar, steps    1–1000: {history.rewards[:1000].mean():.2f} per step")
print(f"on grass, steps 1001–2000: {history.rewards[1000:2000].mean():.2f} per step")
print(f"on grass, steps 3001–4000: {history.rewards[3000:].mean():.2f} per step")
print(f"the tar gait on grass earns {cl.lessons.cycle_reward(grass, tar_gait.cells):.2f}; "
      f"the best grass gait {cl.best_gait(grass).reward_per_step:.2f}")
print("learned gait now:", cl.greedy_cycle(Q, grass, start=ground.state))

# %%
ax = cl.plots.reward_per_step(history.rewards, window=100, best=cl.best_gait(grass).reward_per_step)
ax.set_title("tar until step 1000, then grass")
change = ax.axvline(1000, color="#6d4c41", ls=":")

# %% [markdown]
# When the ground changes, the reward drops at once — for a while even below what the old
# gait earns on grass, because the tar values are now wrong everywhere: as the visited
# moves' values fall, the untried ones look better, and the robot tries them. Nobody
# tells the robot anything; it just keeps learning, and settles on a gait that suits
# grass. This is why the robot learns *all the time*
# instead of learning once and stopping.
#
# ## 7. Save what was learned, and use it again
#
# A Q-table is just numbers: `Q.save(path)` writes them to a small `.npz` file (readable
# by any numpy, no pickle), `cl.QTable.load(path, env)` reads them back and checks they
# fit the robot's grid.

# %%
path = cl.lessons.scratch_folder() / "grass_q.npz"
Q.save(path)
reused = cl.QTable.load(path, env=grass)
print("loaded", reused, "from", path.name)
print("its gait on grass:", cl.greedy_cycle(reused, grass, start=ground.state))

# %% [markdown]
# A robot started with the saved table walks its grass gait from the first step — no
# learning needed. Here it starts in the first cell of that gait and walks greedily
# (ε = 0) with learning switched off (no learner attached) for 200 steps:

# %%
gait = cl.greedy_cycle(reused, grass, start=ground.state)
walker = cl.Agent(cl.Greedy(reused, seed=0))
walk = cl.Experiment(walker, cl.CrawlerSim(surface="grass", noise=1.0, start=gait.cells[0]),
                     steps=200, seed=0).run()
print(f"reward per step with the saved table: {walk.rewards.mean():.2f} "
      f"(the gait's own: {gait.reward_per_step:.2f}; the sensor noise adds a little scatter)")

# %% [markdown]
# ## 8. In the dashboard
#
# The dashboard runs the same learner, with sliders for α, γ and ε that act *while* the
# robot learns, the reward table filling in, the Q-values and the reward curve. Press
# Start, then move the sliders; try carrying the robot onto grass yourself: in the
# *Environment* tab. (Here it learns 300 steps so that the notebook shows something.)

# %% tags=["nbval-ignore-output"]
dashboard = cl.ui.LearningDashboard(cl.CrawlerSim(noise=1.0), alpha=0.5, gamma=0.9, epsilon=0.2,
                                    seed=0)
dashboard.run(300)
dashboard

# %% [markdown]
# ## What you have seen
#
# - Q-learning needs no model: each move's reward and next state improve one Q-value,
#   by α times the TD error.
# - A single run can find the best gait; over many seeds you see how often it does.
# - γ sets what the robot optimises: with γ = 0.5 it learns the near-sighted gait.
# - With noisy rewards a large α keeps shaking the gait; a small α is steadier but slower:
#   the best α lies in between.
# - Learning never stops, so the robot adapts when the ground changes; a Q-table can be
#   saved and reused.
#
# Next lesson: exploration — why the robot sometimes gets stuck, and how to help it.
