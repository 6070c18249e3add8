"""Lesson 03 source (percent format): built into notebooks/solutions/03_q_learning.ipynb."""

# %% [markdown]
# # Lesson 03 — Q-learning: learning without a model
#
# **Time:** about 75 minutes (the update: 10, the loop: 20, the library's run and seeds: 10,
# γ: 5, tar → grass: 15, exercise 3: 10, saving and the dashboard: 5).
#
# **You will**
# - write the Q-learning update (the paper's Algorithm 1), then the whole agent–environment
#   loop: ε-greedy over the possible moves, the update, and a greedy evaluation;
# - let the robot learn a gait from its own experience and read what it learned: the
#   reward curve and the Q-value grid;
# - run the experiments of the paper's lab over many seeds: what γ does, and what α does
#   when the robot is carried from tar onto grass, against a robot that stops learning;
# - choose α and ε for a robot whose floor keeps changing;
# - save what it learned and use it again.
#
# Value iteration (lesson 02) needed the reward table. A robot on a new floor has no
# table. **Q-learning** learns the value of every move, `Q(s, a)`, from the moves it
# makes — one step at a time.

# %%
import crawlerlib as cl

world = cl.recorded_robot(noise=1.5, seed=0)   # the paper's robot: its recorded table, read
best = cl.best_gait(world)                      # with a real encoder's noise (σ 1.5 ticks)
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
# ## 2. The agent–environment loop
#
# The update is one line of Algorithm 2, the paper's loop: observe the state, choose a
# move, make it, observe the reward and the next state, update, repeat. You write it now.
#
# Two things a real robot adds. A joint at its limit cannot move further: the environment
# says which moves are possible in `info["action_mask"]` (1 = possible), and an agent must
# choose only among those — when exploring *and* when choosing the best move. And the
# values of impossible moves are never updated: they stay at their starting value, 0.
# Think about what that does to `max Q(s', ·)` in a cell where every possible move costs
# reward.
#
# ### Exercise 2 — learn, then walk
#
# Write two functions. `learn(env, Q, steps, alpha, gamma, epsilon, rng)` starts with
# `state, info = env.reset()` and makes `steps` moves: ε-greedy over the possible moves
# (`rng.random()`, `rng.choice(possible)`), `env.step(action)`, the Q-learning update with
# the max over the moves possible in the next state, in place in the numpy array `Q`
# (`Q[s, a]`). It returns the list of rewards. `walk(env, Q, steps)` does the same with
# learning off and no exploring — the greedy policy, evaluated — and returns its rewards.
# `np.flatnonzero(info["action_mask"])` lists the possible moves.

# %% tags=["exercise"]
import numpy as np


def learn(env, Q, steps, alpha, gamma, epsilon, rng):
    ### BEGIN SOLUTION
    state, info = env.reset()
    rewards = []
    for _ in range(steps):
        possible = np.flatnonzero(info["action_mask"])
        if rng.random() < epsilon:
            action = int(rng.choice(possible))
        else:
            action = int(possible[np.argmax(Q[state, possible])])
        next_state, reward, terminated, truncated, info = env.step(action)
        possible_next = np.flatnonzero(info["action_mask"])
        delta = reward + gamma * Q[next_state, possible_next].max() - Q[state, action]
        Q[state, action] += alpha * delta
        rewards.append(reward)
        state = next_state
    return rewards
    ### END SOLUTION


def walk(env, Q, steps):
    ### BEGIN SOLUTION
    state, info = env.reset()
    rewards = []
    for _ in range(steps):
        possible = np.flatnonzero(info["action_mask"])
        action = int(possible[np.argmax(Q[state, possible])])
        state, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
    return rewards
    ### END SOLUTION

# %%
loop_ok = cl.lessons.check_learning_loop(learn, walk)

# %% [markdown]
# The check ran your loop on tiny worlds built to show the classic mistakes: one where
# every possible move is negative (there the max over all four entries of `Q[s_next]`
# picks an impossible move's 0), one where an impossible move holds the largest value, and
# a walk that must leave `Q` alone. Now your loop on the paper's robot — the recorded
# table with the sensor noise of a real encoder (σ = 1.5 ticks), like `world` above, in a
# copy of its own — for the lab's 300 moves, then 100 greedy moves with learning off:

# %%
if not loop_ok:   # yours is not right yet: the library's version runs instead
    learn, walk = cl.lessons.reference_learn, cl.lessons.reference_walk
noisy_robot = cl.recorded_robot(noise=1.5, seed=0)
my_Q = np.zeros((25, 4))
online = learn(noisy_robot, my_Q, 300, 0.5, 0.9, 0.2, np.random.default_rng(0))
greedy = walk(noisy_robot, my_Q, 100)
print(f"reward per step while learning: {np.mean(online):.2f}; greedy afterwards: {np.mean(greedy):.2f} "
      f"(the best gait: {best.reward_per_step:.2f})")

# %% [markdown]
# ## 3. The library's loop
#
# The library has the same loop in parts you can swap: a Q-table, a policy (here
# ε-greedy), an agent that acts, and a learner (`cl.QLearning`, your update) watching
# every step; `cl.Experiment` runs them. The paper's robot learned in one episode of 300 steps; on the
# noisy recorded robot we give it 2000 (a little over three minutes of the real robot's servos).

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
# move (scattered by the encoder's noise), the blue line the average of the last 50. It
# starts near zero — the robot knows nothing yet, and trying moves on the ground often
# pushes it back — and climbs towards the best gait's reward per step (the dashed line).

# %%
ax = cl.plots.reward_per_step(history.rewards, window=50, best=best.reward_per_step)

# %% [markdown]
# And what it learned, as the Teachingbox showed it (the paper's Q-value figure): four
# values per cell, one per move, green for good and red for bad, with an arrow for the
# greedy move. Follow the arrows from A3.

# %%
ax = cl.plots.q_values(Q, world)

# %% [markdown]
# ## 4. One run is not an experiment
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
# ## 5. γ: near-sighted robots learn near-sighted gaits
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
# ## 6. α: the paper's tar → grass experiment
#
# In the lab the robot is carried from the tar floor onto grass while it learns. On grass
# the tip slips and sinks in, so every move earns something else, and the best gait is
# another one. The paper asks what the learning rate α does then. Its experiment, as the
# paper ran it: the robot has learned the tar gait (it starts from the values planned for
# tar), walks 1000 steps on tar, is carried onto grass and walks 2000 more, learning all
# the time with noisy rewards (σ = 1.5 ticks), ε = 0.1 and γ = 0.95 (far-sighted enough
# that the tar values lead back to the tar gait from every cell); α ∈ {0.1, 0.5, 0.9},
# 40 seeds each. The yardstick is a **frozen** robot that stops learning and keeps walking the tar
# gait.
#
# **Predict** before you run: which α earns most in the first 500 steps on grass? Which
# ends with the best grass gait most often? Does a learning robot earn more than the
# frozen one, and from when on?

# %%
tar, grass = cl.CrawlerSim(), cl.CrawlerSim(surface="grass")
tar_gait, grass_best = cl.best_gait(tar), cl.best_gait(grass)
planned = cl.value_iteration(tar, gamma=0.95)[1]
frozen_on_grass = cl.lessons.cycle_reward(grass, tar_gait.cells)
carried = cl.lessons.changing_floors([tar, grass, grass], steps_per_floor=1000, alpha=[0.1, 0.5, 0.9],
                                     gamma=0.95, epsilon=0.1, noise=1.5, seeds=40, Q0=planned,
                                     start=tar_gait.cells[0])
print(f"tar gait {tar_gait}; on grass it earns {frozen_on_grass:.2f}; best grass gait {grass_best}")
print(cl.lessons.floor_table(carried, block=500, frozen=[tar_gait.reward_per_step] + [frozen_on_grass] * 2,
                             best=grass_best.reward_per_step))

# %%
ax = None
for alpha in (0.1, 0.5, 0.9):
    ax = cl.plots.learning_curves(carried.rewards[carried.alpha == alpha], ax=ax, window=100,
                                  spread="none", label=f"α = {alpha}")
frozen_line = ax.plot([0, 1000, 1000, 3000], [tar_gait.reward_per_step] * 2 + [frozen_on_grass] * 2,
                      color="#555555", ls=":", label="frozen tar policy")
change = ax.axvline(1000, color="#6d4c41", ls="--", lw=1)
legend = ax.legend(loc="lower right", fontsize=8)

# %% [markdown]
# Read the table row by row and compare it with your prediction. What does each α earn on
# tar, just after the change, and at the end? Does a learning robot earn more than the
# frozen one at all within these 2000 steps on grass — and from which block on? Right
# after a change the old values are wrong everywhere: the visited moves' values fall,
# untried ones start to look better, and the robot tries them — which costs reward before
# it pays. The last columns say how often each α ends with the best grass gait (or within
# 5 % of it). Where were you wrong, and why?

# %% [markdown]
# ### Exercise 3 — a new floor every 1000 steps
#
# Your robot is moved to a new floor every 1000 steps: tar, grass, tar, grass, starting
# with the tar values, noisy rewards (σ = 1.5), γ = 0.95. Choose α and ε so that it earns
# as much as possible over the 4000 steps. Think first: what does a change of floor need
# from α?
# What does ε cost, and does the robot need it to find the new gait? The check runs your
# settings over 30 seeds and compares them with other settings; several pass.

# %% tags=["exercise"]
### BEGIN SOLUTION: my_alpha, my_epsilon = ..., ...
my_alpha, my_epsilon = 0.9, 0.0
### END SOLUTION

# %%
cl.lessons.check_floor_settings(my_alpha, my_epsilon)

# %% [markdown] tags=["solution"]
# *For the teacher:* several settings pass; the check prints what the student's settings
# earned, what the best settings of its grid earn and what a frozen robot earns. Discuss
# why a change of floor needs a fast α (the old values must be unlearned), and whether ε
# is needed at all when a change of floor makes the old gait's values fall by themselves,
# which already sends a greedy robot trying other moves.

# %% [markdown]
# ## 7. Save what was learned, and use it again
#
# A Q-table is just numbers: `Q.save(path)` writes them to a small `.npz` file (readable
# by any numpy, no pickle), `cl.QTable.load(path, env)` reads them back and checks they
# fit the robot's grid.

# %%
final = [g.reward_per_step for g in carried.final_gaits()]
run = max(np.flatnonzero(carried.alpha == 0.5), key=lambda i: final[i])   # the best α = 0.5 run
Q = cl.QTable(grass)
Q.values[:] = carried.Q[run]
path = cl.lessons.scratch_folder() / "grass_q.npz"
Q.save(path)
reused = cl.QTable.load(path, env=grass)
print("loaded", reused, "from", path.name)
print("its gait on grass:", cl.greedy_cycle(reused, grass, start=int(carried.states[run])))

# %% [markdown]
# A robot started with the saved table walks its grass gait from the first step — no
# learning needed. Here it starts in the first cell of that gait and walks greedily
# (ε = 0) with learning switched off (no learner attached) for 200 steps:

# %%
gait = cl.greedy_cycle(reused, grass, start=int(carried.states[run]))
walker = cl.Agent(cl.Greedy(reused, seed=0))
reuse = cl.Experiment(walker, cl.CrawlerSim(surface="grass", noise=1.5, start=gait.cells[0]),
                      steps=200, seed=0).run()
print(f"reward per step with the saved table: {reuse.rewards.mean():.2f} "
      f"(the gait's own: {gait.reward_per_step:.2f}; the sensor noise adds a little scatter)")

# %% [markdown]
# ## 8. In the dashboard
#
# The dashboard runs the same learner, with sliders for α, γ and ε that act *while* the
# robot learns, the reward table filling in, the Q-values and the reward curve. Press
# Start, then move the sliders; try carrying the robot onto grass yourself: in the
# *Environment* tab. (Here it learns 300 steps so that the notebook shows something.)
# Its Q-table starts at 0, as in this lesson (`initial=0.0`); without it the dashboard
# starts from the lab's settings, `cl.LAB_SETTINGS`, whose optimistic Q₀ lesson 04 explains.

# %% tags=["nbval-ignore-output"]
dashboard = cl.ui.LearningDashboard(cl.CrawlerSim(noise=1.0), alpha=0.5, gamma=0.9, epsilon=0.2,
                                    initial=0.0, seed=0)
dashboard.run(300)
dashboard

# %% [markdown]
# ## What you have seen
#
# - Q-learning needs no model: each move's reward and next state improve one Q-value,
#   by α times the TD error.
# - A single run can find the best gait; over many seeds you see how often it does.
# - γ sets what the robot optimises: with γ = 0.5 it learns the near-sighted gait.
# - An agent chooses and maximises only over the moves it can make; evaluating a policy
#   means walking it greedily with learning off.
# - When the floor changes, α decides how fast the old values are unlearned and how much
#   one noisy reading moves them; measured against a robot that stops learning, the
#   table over seeds shows what learning costs and from when it pays, for each α.
# - A Q-table can be saved and reused.
#
# Next lesson: exploration — why the robot sometimes gets stuck, and how to help it.
