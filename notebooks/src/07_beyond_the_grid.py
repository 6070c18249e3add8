"""Lesson 07 source (percent format): built into notebooks/solutions/07_beyond_the_grid.ipynb."""

# %% [markdown]
# # Lesson 07 — Beyond the grid: features instead of tables
#
# **Time:** about 60 minutes.
#
# **You will**
# - see why a table of Q-values stops working when the state is a real number;
# - describe a state by **features** — tile coding, drawn over the state space;
# - compute a linear action value yourself and check it;
# - teach the mountain car to climb out of its valley, and plot what it learned: the
#   cost-to-go surface of Sutton & Barto's Fig. 10.1;
# - balance a pole on a cart with the same learner.
#
# The crawler had 25 states. Its arm could be finer — 9 × 13 positions like the UC
# Berkeley crawler, or servo angles measured in degrees — and then a table needs a row
# for every combination, most of which the robot never visits. Worse: what it learned in
# one cell says nothing about the cell next to it.

# %%
import crawlerlib as cl

car = cl.MountainCar()
state, info = car.reset(seed=0)
print("a state of the mountain car:", state, "(position, velocity)")
cl.lessons.Picture(car.to_svg(), "<the mountain car at the bottom of its valley>")

# %% [markdown]
# ## 1. The mountain car
#
# A car in a valley must reach the flag on the right hill, but its engine is too weak to
# drive straight up. It has to rock back and forth: drive left up the other slope first,
# then use the speed. Actions: push left, do nothing, push right. Reward: −1 per step, so
# the return is minus the number of steps it takes. The state is two real numbers —
# position (−1.2 … 0.5) and velocity (−0.07 … 0.07). No two states are ever exactly the
# same: a table would never see a state twice.
#
# ## 2. Tile coding
#
# Lay a coarse grid (a *tiling*) over the state space: every state falls into exactly one
# tile. Now lay several such grids, each shifted a little. A state switches on one tile
# in each tiling — with 8 tilings, 8 features are 1 and all others 0. Nearby states share
# most of their tiles, so what is learned for one state also changes its neighbours'
# values: the learner **generalises**. Here are three of the eight tilings, and the
# tiles the current state switches on:

# %%
coder = cl.TileCoder(car.low, car.high, tilings=8, tiles=8)
indices, values = coder.active(state)
print(f"{coder.n_features} features; this state switches on {len(indices)}: {indices.tolist()}")
cl.lessons.Picture(cl.continuous.render.tile_coding_svg(coder, tilings=[0, 3, 6], point=state,
                                                        names=("position", "velocity")),
                   "<three tilings over the mountain car's state space, the state's tiles filled>")

# %% [markdown]
# ## 3. A linear action value
#
# Instead of a table, learn one **weight** per feature and action. The value of an action
# is the sum of its weights of the features that are on:
#
# $$Q(s, a) = \sum_i w_{a,i}\, \phi_i(s) = \sum_{i \text{ active in } s} w_{a,i}$$
#
# A TD update changes just those 8 weights (by α δ each), and so the value of every state
# that shares a tile with `s`.
#
# ### Exercise 1 — the value of an action
#
# Write `linear_value(weights, active, action)`: `weights` is a numpy array with one row
# per action and one column per feature; `active` the indices of the features that are on
# (each has the value 1). Return `Q(s, action)`.

# %% tags=["exercise"]
def linear_value(weights, active, action):
    ### BEGIN SOLUTION
    return weights[action, active].sum()
    ### END SOLUTION

# %%
cl.lessons.check_linear_value(linear_value)

# %% [markdown]
# ## 4. Learning to climb
#
# `cl.LinearQ` holds the weights; `cl.LinearSarsaLambda` is SARSA(λ) (lesson 06) on
# them: the TD error is spread over the recently active features. With all weights 0,
# every Q-value is 0 — *optimistic*, because every real return is negative — so even a
# greedy agent (ε = 0) explores: whatever it tried looks worse than the untried. The step
# size α = 0.5/8 is shared by the 8 tilings. 50 episodes, each capped at 5000 steps:

# %% tags=["nbval-ignore-output"]
Q = cl.LinearQ(coder, n_actions=3)
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=1))
agent.add_observer(cl.LinearSarsaLambda(Q, alpha=0.5 / 8, lam=0.9))
climbing = cl.Experiment(agent, car, episodes=50, steps=5000, seed=1, progress=True)
history = climbing.run()

# %%
steps_per_episode = [int(-r) for r in climbing.episode_rewards]
print("steps to the goal, episodes 1–5:  ", steps_per_episode[:5])
print("steps to the goal, episodes 46–50:", steps_per_episode[-5:])
cl.lessons.line_picture(steps_per_episode, label="steps", log=True,
                        title="steps to the goal per episode (log scale)")

# %% [markdown]
# The first episode takes well over a thousand steps of rocking about; after a few dozen
# the car reaches the flag in about 150. Here is one greedy run of the learned car, every
# 20th step (the arrow is the push):

# %%
car_state, _ = car.reset(seed=7)
agent.policy = cl.Greedy(Q, seed=0)
frames, done, step = [car.to_svg(width=200, height=125)], False, 0
while not done and step < 1000:
    car_state, reward, terminated, truncated, _ = car.step(agent.policy.select(car_state))
    done, step = terminated or truncated, step + 1
    if step % 20 == 0 or done:
        frames.append(car.to_svg(width=200, height=125))
print(f"the greedy car reached the goal in {step} steps")
cl.lessons.Picture(cl.lessons.tile(frames, columns=5), f"<{len(frames)} pictures of the car>")

# %% [markdown]
# ## 5. What it learned: the cost to go
#
# For the mountain car, `−max_a Q(s, a)` is the number of steps the car expects to need
# from state `s`: the **cost to go**. Sutton & Barto's Fig. 10.1 shows it as a surface
# over position and velocity. The ridge is the rocking: from the bottom at rest the way
# out is long; moving fast in the right direction, it is short. States the car never
# visited keep their optimistic starting value 0 (the flat parts).

# %%
xs, ys, cost = Q.cost_to_go(car.low, car.high, points=41)
ax = cl.lessons.surface_plot(xs, ys, cost, labels=("position", "velocity", "steps to go"),
                             title="cost to go after 50 episodes")
print(f"the learned cost to go from the valley at rest (x = -0.5, v = 0): "
      f"{-Q.max_value([-0.5, 0.0]):.0f} steps")

# %% [markdown]
# ## 6. Balancing a pole
#
# The same learner, another problem: keep a pole upright on a cart (the classic of
# Barto, Sutton & Anderson, 1983) by pushing the cart left or right every 0.02 s. Four
# state variables now (cart position and velocity, pole angle and angular velocity), so
# the tiles are 4-dimensional; a failure (the pole beyond 12°, or the cart off the track)
# costs −1. An episode lasts at most 500 steps (10 s). 60 episodes:

# %% tags=["nbval-ignore-output"]
pole = cl.PoleBalance(max_steps=500)
pole_coder = cl.TileCoder([-2.4, -2.0, -0.21, -3.0], [2.4, 2.0, 0.21, 3.0], tilings=8,
                          tiles=[4, 4, 8, 8])
pole_Q = cl.LinearQ(pole_coder, n_actions=2)
balancer = cl.Agent(cl.EpsilonGreedy(pole_Q, epsilon=0.0, seed=0))
balancer.add_observer(cl.LinearSarsaLambda(pole_Q, alpha=0.5 / 8, gamma=0.99, lam=0.9))
balancing = cl.Experiment(balancer, pole, episodes=60, steps=500, seed=0, progress=True)
history = balancing.run()

# %%
lengths = cl.lessons.episode_lengths(balancing.history)
print("steps balanced, episodes 1–10: ", lengths[:10])
print("steps balanced, episodes 51–60:", lengths[-10:])

# %% [markdown]
# Now frozen (greedy, learning off) and started from five new positions:

# %%
balancer.policy, balancer.observers = cl.Greedy(pole_Q, seed=0), []
test = cl.Experiment(balancer, cl.PoleBalance(max_steps=500), episodes=5, steps=500, seed=100)
history = test.run()
held = cl.lessons.episode_lengths(test.history)
print("steps held from five new starts:", held)
cl.lessons.Picture(pole.to_svg(), "<the cart and its pole>")

# %% [markdown]
# ## What you have seen
#
# - A table needs a row per state; a continuous state never repeats, and nothing learned
#   in one state helps its neighbours.
# - Features describe a state by a few numbers; with tile coding, a handful of
#   overlapping tiles. A linear Q is a sum of their weights, and one update generalises.
# - The same TD learners (here SARSA(λ)) learn the mountain car and the pole; the learned
#   values can be plotted as a surface over the state space.
#
# This ends the sequence. The teacher's guide (`docs/teaching.md`) lists further
# experiments.
