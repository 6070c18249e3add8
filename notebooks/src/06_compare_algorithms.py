"""Lesson 06 source (percent format): built into notebooks/solutions/06_compare_algorithms.ipynb."""

# %% [markdown]
# # Lesson 06 — Compare algorithms: who learns the gait fastest?
#
# **Time:** about 45 minutes (SARSA: 10, λ and model learning: 5, the race: 15, the
# cliff: 10, reading the race: 5).
#
# **You will**
# - write the SARSA update and see how it differs from Q-learning;
# - meet eligibility traces (λ): passing a reward back along the path at once;
# - learn a model and plan on it after every step (value iteration with model learning);
# - predict, then run a fair race on the noisy robot — the same optimism for everyone,
#   each learner with its own tuned settings, 60 seeds, confidence bands — and explain
#   what surprised you;
# - see where SARSA and Q-learning really differ: on the cliff.

# %%
import crawlerlib as cl

world = cl.recorded_robot(noise=1.5)   # the paper's robot, with a real encoder's noise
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
# model. A move seen once is roughly known (on a noisy robot each reading refines its
# mean). Moves never tried get an *optimistic* value, so the greedy robot goes and tries
# them ("optimism in the face of uncertainty") — it needs no ε at all. It plans after
# every step, which is slow in Python; for the race, `cl.lessons.model_based_runs` runs
# the same learner for many seeds at once.

# %% [markdown]
# ## 4. The race
#
# A fair race gives every learner the same task and the same chances:
#
# - the noisy robot (σ = 1.5 ticks), 1000 steps, γ = 0.9;
# - the same **optimism** for everyone: every value starts at 60, just above what the best
#   gait is worth (ρ / (1 − γ) = 57.5, lesson 02), so untried moves look good to all;
# - each TD learner gets **its own best α and ε** from a small grid (α ∈ {0.3, 0.5, 1},
#   ε ∈ {0, 0.05, 0.1}; λ = 0.8 for the traces), chosen on 30 tuning seeds by what it
#   earns on the way — then the race runs on 60 *other* seeds;
# - the model-based learner is greedy; its untried moves are worth 60 too.
#
# ### Exercise 2 — predict the ranking
#
# Before you run it: rank the learners by the reward they will earn on the way, best
# first. Use these names: `"q_learning"`, `"sarsa"`, `"expected_sarsa"`, `"q_lambda"`,
# `"sarsa_lambda"`, `"model-based"`.

# %% tags=["exercise"]
### BEGIN SOLUTION: my_ranking = [...]
my_ranking = ["model-based", "q_lambda", "sarsa_lambda", "q_learning", "expected_sarsa", "sarsa"]
### END SOLUTION

# %%
ranking_ok = cl.lessons.check_ranking(my_ranking, cl.lessons.RACERS)

# %% tags=["nbval-ignore-output"]
steps, optimism = 1000, 60.0
entries = {}
for algorithm in cl.lessons.progress(["q_learning", "sarsa", "expected_sarsa", "q_lambda",
                                      "sarsa_lambda"], desc="tuning and racing"):
    tuned = cl.lessons.tune(world, algorithm, seeds=range(30), steps=steps, gamma=0.9,
                            initial=optimism, lam=0.8)
    entries[algorithm] = cl.lessons.td_entry(world, algorithm, tuned, seeds=range(100, 160), steps=steps,
                                             gamma=0.9, initial=optimism, lam=0.8)
entries["model-based"] = cl.lessons.model_based_runs(world, seeds=60, steps=steps, gamma=0.9,
                                                    optimistic=optimism)

# %%
print(cl.lessons.race_summary(entries, world))
print("measured ranking by reward on the way:", cl.lessons.ranking(entries))
if ranking_ok:
    print("your prediction:                      ", " > ".join(my_ranking))

# %% [markdown]
# Each line: the settings the learner raced with, how many runs *end* with the best gait
# (and within 5 % of it), the median step from which the greedy gait was the best one for
# good, and the mean reward per step over the whole race with its 95 % confidence
# interval over the 60 runs. Two learners whose intervals overlap have not been told
# apart by this race. The curves, with their 95 % confidence bands:

# %%
ax = None
for name, entry in entries.items():
    x, mean, low, high = cl.lessons.band(entry.rewards, window=50)
    ax = cl.plots.learning_curves(entry.rewards, ax=ax, window=50, spread="none", label=name)
    fill = ax.fill_between(x, low, high, alpha=0.15, lw=0)
line = ax.axhline(best.reward_per_step, color="#2e7d32", ls="--", lw=1.2)
legend = ax.legend(fontsize=8, loc="lower right")

# %% [markdown]
# Compare with your prediction. Which line surprised you? Look at the settings column
# too: which ε did tuning choose for the one-step learners, and what does that do to the
# difference between SARSA and Q-learning?
#
# ### Exercise 3 — explain one surprise
#
# Why can Q-learning, SARSA and Expected SARSA come out exactly alike in this race?
#
# - (a) With the ε the tuning chose, the next action a learner takes is always a greedy
#   one, so SARSA's target Q(s', a'), Expected SARSA's expectation and Q-learning's
#   max Q(s', ·) are the same number.
# - (b) The race is too short for them to differ.
# - (c) The sensor noise hides their differences.

# %% tags=["exercise"]
### BEGIN SOLUTION: why_alike = ...
why_alike = "a"
### END SOLUTION

# %%
cl.lessons.check_answer(why_alike, "a", name="why alike", lesson="06", choices=["a", "b", "c"],
                        hints={"b": "if the targets differed, 60 runs of 1000 steps would show it; "
                                    "compare the settings column: what is ε?",
                               "c": "noise makes runs differ, but these three have the very same "
                                    "rewards step by step: look at their ε and write down the three "
                                    "targets with it."})

# %% [markdown]
# ## 5. Where SARSA and Q-learning differ: the cliff
#
# SARSA learns the value of what the robot *does*, exploring moves included; Q-learning
# the value of the greedy policy, whatever the robot does. With ε = 0 that is the same
# thing. With exploration it is not, and Sutton & Barto's cliff walk (Example 6.6) shows
# it: a 4 × 12 world, start at A3, goal at L3, every move costs 1, and stepping into the
# cliff between them (B3 … K3) costs 100 and ends the episode. Both learners explore with
# ε = 0.1, α = 0.5, 50 seeds:

# %%
cliff = cl.lessons.cliff_world()
walks = {}
for algorithm in ("q_learning", "sarsa"):
    runs = cl.batch_run(cliff, algorithm, seeds=50, steps=3000, alpha=0.5, gamma=1.0, epsilon=0.1)
    rows = [cl.lessons.greedy_path_row(q, cliff) for q in runs.Q]
    walks[algorithm] = rows
    print(f"{algorithm:<11} reward per step while learning {runs.rewards.mean():>6.2f}; its greedy path "
          f"keeps to row {max(set(rows), key=rows.count)} in {rows.count(max(set(rows), key=rows.count))} "
          f"of 50 runs (row 2 is the cliff's edge, row 0 the far side)")

# %% [markdown]
# Read the two lines. Q-learning's values are those of the greedy path, which runs along
# the edge: the shortest way. But the robot still explores, and along the edge one random
# move in ten can step into the cliff — so *while learning* it earns less. SARSA's values
# include its own random moves, so the edge looks as dangerous as it is with ε = 0.1, and
# it learns the path that keeps away from it. Neither is wrong: they answer different
# questions ("what is best if I stop exploring?" and "what is best while I explore like
# this?").
#
# On the crawler, at the ε the tuning chose, there was no difference. Is there one at
# ε = 0.1, with the same optimism? Predict, then see:

# %%
for algorithm in ("q_learning", "sarsa"):
    runs = cl.batch_run(world, algorithm, seeds=range(100, 160), steps=steps, alpha=1.0, gamma=0.9,
                        epsilon=0.1, initial=optimism)
    gaits = [g.reward_per_step for g in runs.greedy_gaits()]
    print(f"{algorithm:<11} ε = 0.1: reward per step on the way {runs.rewards.mean():.2f}, "
          f"final gait within 5 % of the best in {sum(g >= 0.95 * best.reward_per_step for g in gaits)} "
          f"of 60 runs")

# %% [markdown]
# Compare the two lines with the cliff: with exploration on, which of the two earns more
# on the way here, and which ends with better gaits? On the crawler there is no cliff to
# fall off, but there are moves that cost a lot next to the good strokes (lifting the arm
# where the forearm is folded back): a SARSA learner that explores prices them into the
# cells around them.

# %% [markdown]
# ## What you have seen
#
# - SARSA uses the next action actually taken; Q-learning the best one. Without
#   exploration they are the same; with it, SARSA learns what is safe while exploring
#   (the cliff), Q-learning what is best once exploring stops.
# - Eligibility traces spread each TD error over the recent path and speed up learning.
# - Learning a model and planning on it needs the fewest steps on a (nearly)
#   deterministic robot — at the price of planning after every step.
# - "Which algorithm is best" is a question about a task, a budget of steps, the same
#   optimism and tuned parameters — answered by a fair race over many seeds, with
#   confidence intervals, not by one run.
#
# Lesson 07 leaves the grid: what if the state is not a cell but a real number?
