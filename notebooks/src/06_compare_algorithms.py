"""Lesson 06 source (percent format): built into notebooks/solutions/06_compare_algorithms.ipynb."""

# %% [markdown]
# # Lesson 06 — Compare algorithms: who learns the gait fastest?
#
# **Time:** about 60 minutes.
#
# **You will**
# - write the SARSA update and see how it differs from Q-learning;
# - meet eligibility traces (λ): passing a reward back along the path at once;
# - learn a model and plan on it after every step (value iteration with model learning);
# - race them all on the robot's table, over many seeds, and measure which one finds the
#   best gait first — and what learning costs on the way.

# %%
import crawlerlib as cl

world = cl.recorded_robot()
best = cl.best_gait(world)
print("the gait to find:", best)

# %% [markdown]
# ## 1. SARSA: learning about what you actually do
#
# Q-learning's target uses the *best* next move, `max Q(s', ·)`, even when the robot will
# explore instead: it learns the values of the greedy policy (*off-policy*). **SARSA**
# waits one step, sees which move `a'` the robot really takes next, and uses that:
#
# $$\delta = r + \gamma\, Q(s', a') - Q(s, a)$$
#
# Its name is the five things an update needs: S, A, R, S', A'. It learns the value of
# the policy it follows, exploration included (*on-policy*).
#
# ### Exercise 1 — the SARSA update
#
# Write `sarsa_update(Q, s, a, r, s_next, a_next, alpha, gamma)`: like `q_update` of
# lesson 03 (change `Q[s, a]` in place, return δ), but with SARSA's target.

# %% tags=["exercise"]
def sarsa_update(Q, s, a, r, s_next, a_next, alpha, gamma):
    ### BEGIN SOLUTION
    delta = r + gamma * Q[s_next, a_next] - Q[s, a]
    Q[s, a] += alpha * delta
    return delta
    ### END SOLUTION

# %%
cl.lessons.check_sarsa_update(sarsa_update)

# %% [markdown]
# ## 2. Eligibility traces: λ
#
# One-step methods pass a reward back one cell per visit: the good stroke's value reaches
# the cells before it only slowly. With an **eligibility trace** every recently visited
# (cell, move) keeps a fading mark, and each TD error updates all marked entries at once
# — the more recent, the more (the mark shrinks by γλ per step). λ = 0 is the one-step
# method; λ close to 1 passes rewards far back. `cl.QLambda` (Watkins's Q(λ), which cuts
# the trace after an exploring move) and `cl.SarsaLambda` do this.
#
# ## 3. Model learning: remember, then plan
#
# The crawler is almost deterministic: a move from a cell does the same thing every time.
# So why nudge Q by α? `cl.ModelBasedLearner` remembers every move's mean reward and
# where it led, and after every step runs **value iteration** (lesson 02) on this learned
# model. A move seen once is known. Moves never tried get an *optimistic* value, so the
# greedy robot goes and tries them ("optimism in the face of uncertainty") — it needs no
# ε at all.

# %%
Q = cl.QTable(world)
agent = cl.Agent(cl.Greedy(Q, seed=0))
agent.add_observer(cl.ModelBasedLearner(Q, gamma=0.9, optimistic=100.0))
tracker = cl.GaitTracker(Q, world)
run = cl.Experiment(agent, world, steps=300, seed=0)
run.add_step_observer(tracker)
history = run.run()
print("after 300 steps the greedy gait is:", cl.greedy_cycle(Q, world))
print("it was the best gait, for good, after", tracker.steps_to_best(), "steps")

# %% [markdown]
# ## 4. The race
#
# Every learner gets the same task: the robot's table, 2000 steps, γ = 0.9, and — for
# the ones that explore with ε-greedy — α = 0.5, ε = 0.2 (λ = 0.8 for the traces), 50
# seeds each. After every step we note whether the greedy gait is the best one;
# *steps to it* is when it became the best and stayed so. `cl.batch_run` runs the TD
# learners; the model-based learner plans after every step, so it runs one seed at a time
# (12 seeds).

# %% tags=["nbval-ignore-output"]
steps = 2000
results = {}
for algorithm in cl.lessons.progress(["q_learning", "sarsa", "q_lambda", "sarsa_lambda"],
                                     desc="learners"):
    runs = cl.batch_run(world, algorithm, seeds=50, steps=steps, alpha=0.5, gamma=0.9,
                        epsilon=0.2, lam=0.8, track_gait=True)
    results[algorithm] = (runs.steps_to_best(), runs.rewards)

# %% tags=["nbval-ignore-output"]
model_based = ([], [])
for seed in cl.lessons.progress(range(12), desc="model-based runs"):
    Q = cl.QTable(world)
    agent = cl.Agent(cl.Greedy(Q, seed=seed))
    agent.add_observer(cl.ModelBasedLearner(Q, gamma=0.9, optimistic=100.0))
    tracker = cl.GaitTracker(Q, world)
    run = cl.Experiment(agent, world, steps=400, seed=seed)
    run.add_step_observer(tracker)
    history = run.run()
    model_based[0].append(tracker.steps_to_best())
    model_based[1].append(list(history.rewards) + [best.reward_per_step] * (steps - 400))

# %% [markdown]
# (A model-based run that has the best gait after 400 steps keeps it — the model of a
# deterministic robot does not change any more — so we stop it there and count the
# remaining steps at the best gait's reward.)

# %%
results["model-based (optimistic)"] = model_based
print(cl.lessons.race_table(results, steps))

# %% [markdown]
# What the table says, on this robot:
#
# - **Model learning wins by far**: every run has the best gait after about a hundred
#   steps — each move needs to be seen only once, and planning does the rest. It also
#   earns the most on the way. The price is computation (a value iteration after every
#   step) and a model that must fit the world: on a robot whose rewards change (the grass
#   of lesson 03) a remembered mean adapts slowly.
# - **Q-learning beats SARSA** here. SARSA learns the value of what it does, exploration
#   included — and with ε = 0.2, strokes next to bad moves look worse than they are — so
#   it prefers cautious gaits.
# - **Traces help**: Q(λ) and SARSA(λ) earn more on the way than their one-step versions,
#   because a good stroke's value reaches the cells before it at once.
#
# The learning curves (mean over the seeds) show the same race over time:

# %%
ax = None
for name, (_, rewards) in results.items():
    ax = cl.plots.learning_curves(rewards, ax=ax, window=50, spread="none", label=name)
line = ax.axhline(best.reward_per_step, color="#2e7d32", ls="--", lw=1.2)

# %% [markdown]
# ### Exercise 2 — read the race
#
# Which learner has the highest **reward per step over the whole run** in the table
# above? Write its name exactly as in the table.

# %% tags=["exercise"]
### BEGIN SOLUTION: fastest = ...
fastest = "model-based (optimistic)"
### END SOLUTION

# %%
winner = max(results, key=lambda name: cl.lessons.race_mean(results[name]))
cl.lessons.check_answer(fastest, winner, name="highest reward per step", choices=list(results))

# %% [markdown]
# ## What you have seen
#
# - SARSA uses the next action actually taken; Q-learning the best one. With exploration
#   on, that difference decides which gait they settle in.
# - Eligibility traces spread each TD error over the recent path and speed up learning.
# - Learning a model and planning on it needs the fewest steps on a (nearly)
#   deterministic robot — at the price of planning after every step.
# - "Which algorithm is best" is a question about a task, a budget of steps and
#   parameters — answered by measuring over many seeds, not by one run.
#
# Lesson 07 leaves the grid: what if the state is not a cell but a real number?
