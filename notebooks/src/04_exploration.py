"""Lesson 04 source (percent format): built into notebooks/solutions/04_exploration.ipynb."""

# %% [markdown]
# # Lesson 04 — Exploration: why the robot gets stuck, and how to help it
#
# **Time:** about 60 minutes (ε-greedy: 10, ε = 0, the ε sweep and decay: 10, optimistic
# starts: 15, Softmax: 10, VDBE: 10, the human trainer: 5).
#
# **You will**
# - write ε-greedy action selection and check it against the classic bugs;
# - see a robot that never explores (ε = 0) settle in a worse gait, and measure over many
#   seeds how much exploring helps; try decaying ε;
# - find the optimistic starting value that lets a greedy robot learn to walk in the lab's
#   300 actions (about 30 seconds), and explain why a far higher one is slower;
# - try Softmax, and VDBE — the Teachingbox's own exploration, one ε per state;
# - guide the robot yourself, as the human trainer, into states it would not find alone.
#
# A learner only learns about the moves it makes. If it always takes the move that looks
# best *so far*, it never finds out that another one is better: it must sometimes try
# something else — **explore** — and that costs reward now. This is the
# *exploration–exploitation* dilemma.

# %%
import crawlerlib as cl

world = cl.recorded_robot(noise=1.5, seed=0)   # the paper's robot, read with a real encoder's
best = cl.best_gait(world)                      # noise (σ 1.5 ticks), as in lesson 03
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
# But look at the last column: what the robot *earns* while learning hardly grows beyond
# ε = 0.1, and at ε = 0.5 it falls — it finds better gaits, and pays for them with more
# random moves. The learning curves show both sides: more exploration learns more, but the
# curve of ε = 0.5 stays lower, because half its moves are random.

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
    below = next(t for t in range(1, 2001) if 0.5 * (1 - rate) ** t < 0.1)
    print(f"decay_rate = {rate}: ε below 0.1 after {below} steps, {0.5 * (1 - rate) ** 2000:.3f} "
          "after 2000")
    print(cl.lessons.sweep_table(decayed))

# %% [markdown]
# Compare with the constant ε = 0.5 line above. Decay is a bet: if ε falls too fast
# (0.005: below 0.1 after about 320 steps) the robot stops exploring before it has found
# the best gait and ends up almost as stuck as the greedy one. In the dashboard you can
# lower ε by hand, when *you* think the robot has seen enough.

# %% [markdown]
# ## 4. Optimism: let the values do the exploring
#
# There is another way to make a greedy robot try things: start every Q-value *high*.
# A move the robot has not tried then looks better than every move it knows, so it tries
# it; each try brings that value down towards the truth (Sutton & Barto §2.6, "optimistic
# initial values"). No random moves are needed at all.
#
# The paper's robot learned a forward gait in about 30 seconds. Here is that lab: the
# recorded robot with the sensor noise of a real encoder (σ = 1.5 ticks), 300 actions of
# 0.1 s each, and the lab's settings (`cl.LAB_SETTINGS`): Q-learning with α = 1 (trust
# each reading), γ = 0.95 and **ε = 0**. Only the starting value of the Q-table is yours.
#
# ### Exercise 2 — a starting value that makes 300 actions enough
#
# Think before you try: what are the values of this robot worth once it walks well?
# (Lesson 02: a gait that earns ρ per step is worth about ρ / (1 − γ).) What happens if
# every untried move starts far below that — or far above? Set `my_initial`; the check
# runs your value over 200 seeds and compares it with others.

# %% tags=["exercise"]
### BEGIN SOLUTION: my_initial = ...
my_initial = 60
### END SOLUTION

# %%
cl.lessons.check_initial_value(my_initial)

# %% [markdown]
# Now the whole picture — every starting value the check compared, 200 seeds each:

# %%
lab = cl.lessons.optimism_experiment(list(cl.lessons.optimism_check.INITIALS))
print(f"{'initial':>8} | walks forward after 300 actions | gait per step")
for initial, (forward, gait) in cl.lessons.optimism_table(lab).items():
    print(f"{initial:>8g} | {forward:>30.0%} | {gait:>12.2f}")
gamma = cl.LAB_SETTINGS["gamma"]
print(f"300 actions × 0.1 s = {300 * 0.1:.0f} s; the best gait earns {best.reward_per_step:.2f} per step, "
      f"worth about {best.reward_per_step / (1 - gamma):.0f} at γ = {gamma:g}; the lab starts at "
      f"{cl.LAB_SETTINGS['initial']:g}")

# %% [markdown]
# **Explain** (in a sentence or two, in a cell of your own): why do starting values far
# above the true ones make the robot *slower* to walk, although it explores more? What
# does a starting value Q₀ make the greedy robot look for? (Hint: a move that earns r and
# leads to moves still at Q₀ is worth about r + γ·Q₀.)

# %% [markdown] tags=["solution"]
# *For the teacher:* an untried move keeps the value Q₀, a tried one about r + γ·Q₀; the
# greedy robot leaves a gait as long as its moves earn less than about (1 − γ)·Q₀ per step,
# so Q₀ sets the robot's aspiration. Far above the true values (the table above prints
# what the best gait is worth), every move must be tried many times before its value has
# come down — the 300 actions are spent trying, not walking.

# %% [markdown]
# ## 5. Softmax
#
# ε-greedy explores blindly: a random move may be one the robot already knows is terrible.
# **Softmax** explores in proportion to how good moves look:
#
# $$P(a) = \frac{e^{Q(s,a)/T}}{\sum_b e^{Q(s,b)/T}}$$
#
# The *temperature* T sets how greedy it is: T → 0 is greedy, a large T nearly random.
#
# ### Exercise 3 — Softmax probabilities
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
# ticks. **Predict**: which of T = 1, 10 and 50 behaves most like ε = 0? Then try them,
# 100 seeds each, 2000 steps, α = 0.5 (the runs draw their moves as `cl.Softmax` does,
# all seeds at once):

# %%
temperatures = cl.lessons.changing_floors([world], steps_per_floor=2000, alpha=0.5,
                                          temperature=[1.0, 10.0, 50.0], seeds=100)
print(cl.lessons.exploration_table(
    {f"Softmax T = {t:g}": cl.lessons.subset(temperatures, temperatures.temperature == t)
     for t in (1.0, 10.0, 50.0)}, best.reward_per_step))

# %% [markdown]
# When the differences between Q-values (tens of ticks) are large compared with T, the
# best-looking move wins nearly every draw: Softmax is then practically greedy. A large T
# explores — but more among the moves that look good than among those known to be bad.

# %% [markdown]
# ## 6. VDBE: explore where the values still change
#
# One ε for the whole robot is a compromise: states whose values have long settled still
# get random moves, and states the robot hardly knows get too few. The Teachingbox's own
# method, **VDBE** (value-difference based exploration, Tokic 2010), gives every state its
# own ε(s) and drives it by how much learning still changes the values there: after each
# step, with Δ the change of the value just updated,
#
# $$\varepsilon(s) \leftarrow \delta \cdot \frac{1 - e^{-|\Delta|/\sigma}}{1 + e^{-|\Delta|/\sigma}} + (1 - \delta)\,\varepsilon(s)$$
#
# with δ = 1/4 (one over the number of actions). Where Δ stays near 0 the robot stops
# exploring; where the values move — at the start, or after the ground changed — it
# explores again. σ, in ticks, says how big a change counts. `cl.VDBE` is a policy and an
# observer at once (it must see the values change). Watch ε at the robot's state on the
# recorded robot; at step 1500 its floor turns slippery (`cl.lessons.slippery_floor`:
# every forward move earns half, every backward move costs half as much again).
# This one run reads the robot **without** encoder noise, and says so: here every change
# of ε(s) comes from learning and from the floor, not from the sensor; the measurement
# after it shows what the noise does to VDBE.

# %%
robot = cl.recorded_robot()   # noise-free on purpose (see above)
slippery = cl.lessons.slippery_floor(robot)
Q = cl.QTable(robot)
vdbe = cl.VDBE(Q, sigma=1.0, seed=0)
agent = cl.Agent(vdbe)
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
agent.add_observer(vdbe)
run = cl.Experiment(agent, robot, steps=3000, seed=0)
at_state = []


def watch(experiment, record):
    at_state.append(vdbe.epsilon_of(robot.state))
    if len(at_state) == 1500:
        robot.rewards[...] = slippery.rewards      # the floor changes under the robot


run.add_step_observer(watch)
walked = run.run()
for start in range(0, 3000, 500):
    print(f"steps {start + 1:>4}–{start + 500}: mean ε(s) {sum(at_state[start:start + 500]) / 500:.3f}, "
          f"reward per step {walked.rewards[start:start + 500].mean():.2f}")

# %% [markdown]
# Does one ε per state make the setting less delicate? **Predict** first: which is less
# sensitive to its knob over a factor of 100 — VDBE's σ or ε-greedy's ε? Then measure, on
# the noisy recorded robot (`world`, σ = 1.5 ticks of noise), 2000 steps, α = 0.5, 100
# seeds each:

# %%
noisy = world
vdbe_runs = cl.lessons.changing_floors([noisy], steps_per_floor=2000, alpha=0.5, epsilon=1.0,
                                       sigma=[0.1, 0.3, 1.0, 3.0, 10.0], seeds=100)
by_sigma = {f"VDBE σ = {s:g}": cl.lessons.subset(vdbe_runs, vdbe_runs.sigma == s)
            for s in (0.1, 0.3, 1.0, 3.0, 10.0)}
eps_runs = cl.lessons.changing_floors([noisy], steps_per_floor=2000, alpha=0.5,
                                      epsilon=[0.005, 0.015, 0.05, 0.15, 0.5], seeds=100)
by_eps = {f"ε-greedy ε = {e:g}": cl.lessons.subset(eps_runs, eps_runs.epsilon == e)
          for e in (0.005, 0.015, 0.05, 0.15, 0.5)}
print(cl.lessons.exploration_table({**by_sigma, **by_eps}, best.reward_per_step))
for name, groups in (("VDBE over σ 0.1–10", by_sigma), ("ε-greedy over ε 0.005–0.5", by_eps)):
    low, high, worst, top = cl.lessons.spread(groups, best.reward_per_step)
    print(f"{name:<26}: within 5 % of the best gait in {low:.0%}–{high:.0%} of the runs, "
          f"{worst:.2f}–{top:.2f} per step on the way")

# %% [markdown]
# Compare the two ranges with your prediction. On this noisy robot the sensor noise itself
# changes the values after every step, so a small σ takes the noise for "still learning"
# and keeps exploring; a large σ stops exploring early. Whichever knob is less delicate
# here, neither is free of tuning: what VDBE buys is that its ε *follows* the robot — as
# the slippery-floor run above shows. (`cl.VDBESoftmax`, Tokic & Palm 2011, explores by
# Softmax instead of uniformly when it explores. VDBE is in the dashboard's policy list.)

# %% [markdown]
# ## 7. The human trainer shows the way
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
seeds = range(100, 130)   # the same, over 30 other seeds, with the demonstration and without
shown = [cl.lessons.demonstrated(world, s).reward_per_step for s in seeds]
alone = [cl.lessons.demonstrated(world, s, moves=[]).reward_per_step for s in seeds]
found = sum(abs(g - best.reward_per_step) < 1e-9 for g in shown)
print(f"over {len(seeds)} seeds the greedy robot ends with the best gait in {found} runs after the "
      f"demonstration, in {sum(abs(g - best.reward_per_step) < 1e-9 for g in alone)} without it")

# %% [markdown]
# Twenty-three moves of guidance did what the greedy robot never did alone in 2000 (the
# ε = 0 line of the sweep above): it saw the good stroke, its Q-values there became large,
# and greedy choices lead back to it. Over other seeds (printed above) it happens in most
# runs, but not in every one: on the noisy robot a run can still settle in a worse gait.
# Random exploration finds the gait too —
# look at the ε = 0.5 line — but pays for it with a random move every other step, for the
# whole run; the demonstration costs 23 moves, once.
# In the dashboard: choose the *Human trainer* tab, press the arrows (or the arrow keys
# and W A S D while the mouse pointer is over the robot), then switch the policy back to
# Greedy or ε-greedy. *Record* keeps your demonstration, so you can replay it into a
# fresh learner. The dashboard below starts like the robot above (Q₀ = 0, α 0.5, γ 0.9):
# its own default is the lab's optimistic Q₀ (`cl.LAB_SETTINGS`), with which a greedy
# robot explores without any help (section 4).

# %% tags=["nbval-ignore-output"]
dashboard = cl.ui.LearningDashboard(world, policy="Human trainer", alpha=0.5, gamma=0.9, epsilon=0.0,
                                    initial=0.0, seed=1)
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
# - Optimistic starting values make a greedy robot explore; the starting value sets what
#   it looks for, and far too high a value wastes the 300 actions on trying.
# - VDBE gives every state its own ε, high where the values still change.
# - A few guided moves from a human trainer can replace a lot of blind exploration.
#
# Next lesson: the real robot.
