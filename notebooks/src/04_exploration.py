"""Lesson 04 source (percent format): built into notebooks/solutions/04_exploration.ipynb."""

# %% [markdown]
# # Lesson 04 — Exploration: why the robot gets stuck, and how to help it
#
# **Time:** about 60 minutes.
#
# **You will**
# - write ε-greedy action selection and check it against the classic bugs;
# - see a robot that never explores (ε = 0) settle in a worse gait, and measure over many
#   seeds how much exploring helps;
# - try decaying ε and Softmax exploration;
# - guide the robot yourself, as the human trainer, into states it would not find alone.
#
# A learner only learns about the moves it makes. If it always takes the move that looks
# best *so far*, it never finds out that another one is better: it must sometimes try
# something else — **explore** — and that costs reward now. This is the
# *exploration–exploitation* dilemma.

# %%
import crawlerlib as cl

world = cl.recorded_robot()
best = cl.best_gait(world)
print("the gait to find:", best)

# %% [markdown]
# ## 1. ε-greedy
#
# With probability ε the robot makes a random move (explore); otherwise the move with the
# highest Q-value (exploit). ε = 0 is purely greedy, ε = 1 purely random.
#
# ### Exercise 1 — ε-greedy selection
#
# Write `epsilon_greedy(q_values, epsilon, rng)`: `q_values` holds the four action values
# of the current state; `rng` is a numpy random generator — take every random number from
# it (`rng.random()` is uniform in [0, 1), `rng.integers(4)` a random action). Return the
# chosen action's number.

# %% tags=["exercise"]
def epsilon_greedy(q_values, epsilon, rng):
    ### BEGIN SOLUTION
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    return int(q_values.argmax())
    ### END SOLUTION

# %%
cl.lessons.check_epsilon_greedy(epsilon_greedy)

# %% [markdown]
# The check draws thousands of actions with ε = 0, 0.2 and 1 and counts how often the
# best one comes out: with ε = 0.2 that should be 1 − ε + ε/4 = 85 % (a random move can
# be the best one too). Two bugs it is built to catch are famous because the agent still
# "learns something": the comparison the wrong way round (`>` instead of `<`: the agent
# explores 80 % of the time) and forgetting the greedy branch (always random).
#
# ## 2. ε = 0: stuck in a worse gait
#
# Start with all Q-values 0 and never explore. The first move that earns something
# positive looks better than every untried move (still 0), so the robot repeats it — and
# never tries the rest.

# %%
Q = cl.QTable(world)
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=1))
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
history = cl.Experiment(agent, world, steps=2000, seed=1).run()
print("greedy robot's gait:", cl.greedy_cycle(Q, world))
print("the best gait:      ", best)
print(f"different moves it tried: {len(set(zip(history.state, history.action)))} "
      f"of the {Q.valid.sum()} possible")

# %% [markdown]
# Is that bad luck? Run 100 seeds for each ε (ties between equal Q-values are broken at
# random, so even ε = 0 runs differ):

# %%
sweep = cl.batch_run(world, "q_learning", seeds=100, steps=2000, alpha=0.5, gamma=0.9,
                     epsilon=[0.0, 0.1, 0.2, 0.3, 0.5])
print(cl.lessons.sweep_table(sweep, by="epsilon", show_gait=True))

# %% [markdown]
# No greedy run finds the best gait; the more the robot explores, the more often it does.
# But look at the last column: what the robot *earns* while learning stops growing after
# ε = 0.1 — it finds better gaits, and pays for them with more random moves. The learning curves show both sides: more exploration
# learns more, but the curve of ε = 0.5 stays lower, because half its moves are random.

# %%
ax = cl.plots.learning_curves(sweep, by="epsilon", window=50, spread="none",
                              best=best.reward_per_step)

# %%
ax = cl.plots.parameter_sweep(sweep, "epsilon", metric="gait", best=best.reward_per_step)

# %% [markdown]
# ## 3. Decaying ε
#
# The obvious fix: explore a lot at first, less later. With exponential decay ε shrinks
# by the fraction `decay_rate` after every step. Start at ε = 0.5 and compare decay
# rates:

# %%
for rate in (0.001, 0.005):
    decayed = cl.batch_run(world, "q_learning", seeds=100, steps=2000, alpha=0.5, gamma=0.9,
                           epsilon=0.5, decay="exponential", decay_rate=rate)
    print(f"decay_rate = {rate}: ε after 2000 steps = {0.5 * (1 - rate) ** 2000:.3f}")
    print(cl.lessons.sweep_table(decayed))

# %% [markdown]
# Compare with the constant ε = 0.5 line above. Decay is a bet: if ε falls too fast
# (0.005: below 0.1 after about 320 steps) the robot stops exploring before it has found
# the best gait and ends up almost as stuck as the greedy one. In the dashboard you can
# lower ε by hand, when *you* think the robot has seen enough.
#
# ## 4. Softmax
#
# ε-greedy explores blindly: a random move may be one the robot already knows is terrible.
# **Softmax** explores in proportion to how good moves look:
#
# $$P(a) = \frac{e^{Q(s,a)/T}}{\sum_b e^{Q(s,b)/T}}$$
#
# The *temperature* T sets how greedy it is: T → 0 is greedy, a large T nearly random.
#
# ### Exercise 2 — Softmax probabilities
#
# Write `softmax_probabilities(q_values, temperature)`, returning an array of the four
# probabilities. (Mind large Q-values: `np.exp(1000)` overflows. Subtracting the largest
# value from all of them first changes nothing in the result.) `q_values` is a numpy
# array, so `q_values.max()`, `(q_values - m) / temperature`, `np.exp(...)` and `.sum()`
# work on all four values at once.

# %% tags=["exercise"]
def softmax_probabilities(q_values, temperature):
    import numpy as np
    ### BEGIN SOLUTION
    weights = np.exp((q_values - q_values.max()) / temperature)
    return weights / weights.sum()
    ### END SOLUTION

# %%
cl.lessons.check_softmax(softmax_probabilities)

# %% [markdown]
# T is measured in the same unit as Q — here ticks, and the crawler's Q-values are tens of
# ticks. Try three temperatures, 10 seeds each, with the library's `cl.Softmax`:

# %% tags=["nbval-ignore-output"]
results = {}
for temperature in cl.lessons.progress([1.0, 10.0, 50.0], desc="temperatures"):
    gaits = []
    for seed in range(10):
        Q = cl.QTable(world)
        agent = cl.Agent(cl.Softmax(Q, temperature=temperature, seed=seed))
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
        cl.Experiment(agent, world, steps=2000, seed=seed).run()
        gaits.append(cl.greedy_cycle(Q, world).reward_per_step)
    results[temperature] = gaits

# %%
for temperature, gaits in results.items():
    found = sum(g >= best.reward_per_step - 1e-9 for g in gaits)
    print(f"T = {temperature:>4g}: best gait in {found:>2} of {len(gaits)} runs")

# %% [markdown]
# With T = 1 the differences between Q-values (tens of ticks) are huge compared with T,
# so Softmax is practically greedy and gets stuck like ε = 0. With T = 50 it explores a
# lot — but mostly among moves that are not terrible.
#
# ## 5. The human trainer shows the way
#
# The greedy robot of section 2 was stuck because it never tried the good stroke in rows
# 3–4. In the paper's lab a student can take over with the *Human trainer* buttons and
# walk the robot there; Q-learning watches these moves like any others. Here: 3 moves
# down to A3, then the stroke A3 → B3 → B4 → A4 → A3 five times — then the robot goes on
# by itself, **greedily** (ε = 0).

# %%
Q = cl.QTable(world)
trainer = cl.HumanTrainer(Q)
for move in ["DOWN"] * 3 + ["RIGHT", "DOWN", "LEFT", "UP"] * 5:
    trainer.push(move)
agent = cl.Agent(trainer)
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
experiment = cl.Experiment(agent, world, steps=2000, seed=1)
experiment.run(trainer.waiting)                      # the demonstration
agent.policy = cl.EpsilonGreedy(Q, epsilon=0.0, seed=1)  # then greedy, alone
history = experiment.run()
print("after a 23-move demonstration, the greedy robot walks:", cl.greedy_cycle(Q, world))
print(f"reward per step over its last 1000 steps: {history.rewards[-1000:].mean():.2f}")

# %% [markdown]
# Twenty-three moves of guidance did what thousands of random ones did not: the robot saw
# the good stroke, its Q-values there became large, and greedy choices lead back to it.
# (Over 30 seeds it happens every time — `tests/notebooks/test_lesson_claims.py` checks.)
# In the dashboard: choose the *Human trainer* tab, press the arrows (or W A S D), then
# switch the policy back to Greedy or ε-greedy. *Record* keeps your demonstration, so
# you can replay it into a fresh learner.

# %% tags=["nbval-ignore-output"]
dashboard = cl.ui.LearningDashboard(world, policy="Human trainer", epsilon=0.0, seed=1)
for move in ["DOWN"] * 3 + ["RIGHT", "DOWN", "LEFT", "UP"] * 5:
    dashboard.push(move)
dashboard.set_policy("Greedy")
dashboard.run(300)
dashboard

# %% [markdown]
# ## What you have seen
#
# - A greedy learner with zero initial values gets stuck in the first gait that pays;
#   over 100 seeds it never finds the best one.
# - Exploring (ε > 0) finds the best gait more often, at the price of reward while
#   learning; decaying ε too fast brings the problem back.
# - Softmax explores by value; its temperature is in the units of Q.
# - A few guided moves from a human trainer can replace a lot of blind exploration.
#
# Next lesson: the real robot.
