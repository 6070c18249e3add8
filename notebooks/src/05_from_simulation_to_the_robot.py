"""Lesson 05 source (percent format): built into notebooks/solutions/05_from_simulation_to_the_robot.ipynb."""

# %% [markdown]
# # Lesson 05 — From simulation to the robot
#
# **Time:** about 45 minutes (learn in simulation: 5, the serial line: 10, the policy on
# the robot: 10, learning on from the simulator's values: 10, calibrating: 10).
#
# **You will**
# - learn a gait in the simulator;
# - talk to a robot over a serial line: read its replies byte by byte;
# - run the simulation-learned policy on the robot **greedily, with learning off** — and
#   see how much of it survives the move to the real thing;
# - switch learning on and measure over seeds whether starting from the simulator's values
#   beats starting from scratch;
# - calibrate the simulator to a robot it does not fit (`cl.fit_crawler`) and watch the
#   transfer improve; do the same with the dashboard's environment switch.
#
# No hardware needed: a **virtual robot** answers the paper's serial protocol byte for
# byte, exactly as the crawler's radio module does — here on a local network port
# (`socket://127.0.0.1:…`, which the serial driver opens like a port, on every operating
# system; `python -m crawlerlib.robot.virtual` in a terminal serves it on a real
# pseudo-terminal device such as `/dev/pts/3` instead). Its body is the table recorded
# from the paper's real robot, read with a real encoder's noise, so it behaves like the
# real one — not like our simulator. With a real crawler, replace the virtual robot's
# address by the robot's port (see section 7).

# %%
import crawlerlib as cl

lab = cl.LAB_SETTINGS                 # the lab's learner: Q-learning, α, γ, ε, Q₀
sim = cl.CrawlerSim(noise=1.5)        # the simulator, fitted to the paper's robot
print("the lab's settings:", lab)
print("simulator's best gait:", cl.best_gait(sim))

# %% [markdown]
# ## 1. Learn in simulation
#
# Learning on a robot is slow (every move takes the servos about 0.1 s) and wears it out,
# so we learn in simulation first: the lab's settings (lesson 04), 2000 simulated steps —
# a fraction of a second here, more than three minutes on the real robot.

# %% tags=["nbval-ignore-output"]
Q = cl.QTable(sim, initial=lab["initial"])
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=lab["epsilon"], seed=0))
agent.add_observer(cl.QLearning(Q, alpha=lab["alpha"], gamma=lab["gamma"]))
in_simulation = cl.Experiment(agent, sim, steps=2000, seed=0, progress=True).run()

# %%
sim_gait = cl.greedy_cycle(Q, sim)
print("learned in simulation:", sim_gait)
saved_to = Q.save(cl.lessons.scratch_folder() / "simulation_q.npz")

# %% [markdown]
# ## 2. The serial line
#
# The robot and the PC exchange short frames at 19,200 baud:
# `[type][length][data …]`. To walk, the PC sends `0x1B 0x01 <action>` (WALK_AND_RETURN,
# one data byte, the action number — the same UP = 0 … RIGHT = 3 as everywhere). The
# robot moves, then replies with five bytes: `[type][3][x][y][reward]` — its new column
# `x`, its row `y`, and the encoder ticks counted during the move as a **signed** byte
# (from −128 to 127).
#
# ### Exercise 1 — read a reply
#
# Write `parse_reply(frame)`: `frame` is the 5-byte reply (a `bytes` object; `frame[2]`
# is a number from 0 to 255). Return `(x, y, reward)`.

# %% tags=["exercise"]
def parse_reply(frame):
    ### BEGIN SOLUTION
    reward = frame[4] - 256 if frame[4] >= 128 else frame[4]
    return frame[2], frame[3], reward
    ### END SOLUTION

# %%
cl.lessons.check_parse_reply(parse_reply)

# %% [markdown]
# A forgotten sign is a classic robot bug: a robot pushed back by 6 ticks would be
# rewarded with 250 — and learn to walk backwards as fast as it can.
#
# ## 3. Connect to the (virtual) robot
#
# Start the virtual robot (in a background thread, on a free port of this computer). By
# default it is the paper's robot as recorded, and like the hardware it reads its encoder
# with noise (σ = 1.5 ticks), so two readings of the same move can differ. One thing is
# changed, `move_time=0`, and only for time: the hardware's servos take 0.1 s a move (300
# moves: the paper's 30 s), and so does the virtual robot by default, but this notebook
# makes over three thousand moves on virtual robots — more than five minutes at that
# pace (the cells that close the robots count the moves) — and must run in seconds; with
# `move_time=0` each move is instant. Then connect
# `cl.CrawlerRobot`, the Gymnasium environment that speaks the protocol. It is a normal
# environment, like the simulator: `reset`, `step`, `valid_actions`…

# %%
virtual = cl.VirtualRobot(transport="tcp", move_time=0, seed=0).start()   # noisy, like the hardware
robot = cl.CrawlerRobot(virtual.url, baudrate=19200)
state, info = robot.reset()
print("connected; the robot reports that its arm is in", robot.label(state))
state, reward, terminated, truncated, info = robot.step(cl.Action.DOWN)
print("DOWN →", robot.label(state), "reward", reward)
print("the last bytes on the line:")
for when, direction, data in list(robot.log)[-2:]:
    print(f"  {direction}: {data.hex(' ')}")

# %% [markdown]
# ## 4. The learned policy on the robot, learning off
#
# The Q-table from the simulator fits the robot (same 5 × 5 cells, same actions), so we
# can use it directly. First **evaluate**: a greedy policy (no exploration) and no
# learner attached (nothing changes in Q). 200 moves:
#
# ### Exercise 2 — greedy, but only possible moves
#
# The robot's environment says in `info["action_mask"]` which moves are possible
# (1) — a joint at its limit cannot move further, and an impossible command is simply
# not sent. Write `greedy_action(q_values, mask)`: the possible action with the highest
# value.

# %% tags=["exercise"]
def greedy_action(q_values, mask):
    ### BEGIN SOLUTION
    best = None
    for a in range(len(q_values)):
        if mask[a] and (best is None or q_values[a] > q_values[best]):
            best = a
    return best
    ### END SOLUTION

# %%
cl.lessons.check_greedy_action(greedy_action)

# %% [markdown]
# `cl.Greedy` does the same (and breaks ties at random). Now the evaluation run:

# %%
evaluation = cl.Experiment(cl.Agent(cl.Greedy(Q, seed=0)), robot, steps=200, seed=0).run()
real = cl.recorded_robot()    # the table the virtual robot's body is made of (without its noise)
real_best = cl.best_gait(real)
on_robot_gait = cl.greedy_cycle(Q, real, start=robot.state)
print(f"in simulation this gait earned {sim_gait.reward_per_step:.2f} per step")
print(f"on the robot, greedy, learning off: {evaluation.rewards[20:].mean():.2f} per step "
      f"(the robot's best gait: {real_best.reward_per_step:.2f})")
print("on the robot it walks", "forwards" if on_robot_gait.reward_per_step > 0 else "backwards", "—",
      on_robot_gait)

# %% [markdown]
# A simulator fitted to this robot's table carries its gait over: the numbers above say how
# much of the robot's best gait it reaches, with learning off. No model is the robot,
# though — the *reality gap* — so: keep learning, on the robot.
#
# ## 5. Learning on from the simulator's values
#
# Same Q-table, now with a learner attached and the lab's settings, 1000 moves (about
# 100 s on the hardware):

# %% tags=["nbval-ignore-output"]
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=lab["epsilon"], seed=0))
agent.add_observer(cl.QLearning(Q, alpha=lab["alpha"], gamma=lab["gamma"]))
on_robot = cl.Experiment(agent, robot, steps=1000, seed=0, progress=True).run()

# %%
print("after learning on the robot it walks:", cl.greedy_cycle(Q, real, start=robot.state))
print(f"reward per step, first 200 moves: {on_robot.rewards[:200].mean():.2f}, "
      f"last 200: {on_robot.rewards[-200:].mean():.2f}")
ax = cl.plots.reward_per_step(on_robot.rewards, window=50, best=real_best.reward_per_step)

# %% [markdown]
# Did the simulator's values help, compared with starting from scratch? One run cannot
# say. **Predict** first: from the simulator's values or from the lab's optimistic start —
# which finds the robot's best gait sooner, and which earns more on the way? Then 40
# seeds each (`batch_run` on the robot's table with its noise — what the virtual robot is
# made of): every seed learns 2000 steps in the simulator, then 1000 on the robot.

# %%
noisy_robot = cl.recorded_robot(noise=1.5)
settings = {"alpha": lab["alpha"], "epsilon": lab["epsilon"]}
learned = cl.batch_run(sim, lab["algorithm"], seeds=40, steps=2000, gamma=lab["gamma"],
                       initial=lab["initial"], **settings)
starts = {
    "from the simulator's values": cl.lessons.prior_entry(noisy_robot, learned.Q, seeds=range(40),
                                                          steps=1000, gamma=lab["gamma"], **settings),
    "from scratch (Q₀ = lab's)": cl.lessons.td_entry(noisy_robot, lab["algorithm"], settings, seeds=range(40),
                                                     steps=1000, gamma=lab["gamma"], initial=lab["initial"]),
}
print(cl.lessons.race_summary(starts, noisy_robot))

# %% [markdown]
# Compare with your prediction. "Holds best from" is the median step after which the
# greedy gait was the robot's best one for good. A simulator helps as much as it resembles
# the robot; this one was fitted to this robot's table. What if the robot changes?

# %% [markdown]
# Always close the port when done (the next program that wants the robot needs it):

# %%
moves = int(robot.move_counts.sum())
robot.close()
virtual.stop()
print(f"closed after {moves} moves (at the hardware's 0.1 s a move: {moves * 0.1:.0f} s)")

# %% [markdown]
# ## 6. Calibrate your simulator
#
# Your lab's robot is not the paper's: here it walks on a slippery floor (every move that
# pushes the body forward earns half, every move that pulls it back costs half as much
# again). Connect it, and walk the simulator's plan on it, greedily, learning off.
#
# This one robot reads its encoder **without noise**, on purpose: its rewards are small
# (its best gait earns 1.25 ticks per step, against 5.75 on the lab floor), so the
# encoder's σ = 1.5 ticks would drown them: with that noise, the fit below, made from
# the same 600 random moves, gives a simulator whose plan walks *backwards* here
# (`tests/notebooks/test_lesson_claims.py` checks). On a real slippery floor you would
# measure much longer.

# %%
slippery = cl.lessons.slippery_floor(cl.recorded_robot())   # exact readings: see above
other = cl.VirtualRobot(slippery, transport="tcp", move_time=0, seed=1).start()
robot2 = cl.CrawlerRobot(other.url, baudrate=19200)
robot2.reset()


def planned_on(world):
    """A Q-table holding the values value iteration plans on ``world``."""
    table = cl.QTable(robot2)
    table.values[:] = cl.lessons.finite(cl.value_iteration(world, gamma=lab["gamma"])[1])
    return table


walk = cl.Experiment(cl.Agent(cl.Greedy(planned_on(sim), seed=0)), robot2, steps=200, seed=0).run()
print(f"the simulator's plan on the slippery robot: {walk.rewards[20:].mean():.2f} per step "
      f"(its best gait: {cl.best_gait(slippery).reward_per_step:.2f})")

# %% [markdown]
# To fit the simulator to this robot, first let the robot measure its own table: 600
# random moves, every reading written into the cell it came from (lesson 01). Then
# `cl.fit_crawler(table)` searches the simulator's physical parameters — lengths, joint
# ranges, grip — for the one whose table is closest to the measured one (system
# identification). The search takes a minute or so; set `fit_now = True` to run it, or
# keep the result of the same search made in advance (`cl.lessons.slippery_fit()`).

# %%
wander = cl.Experiment(cl.Agent(cl.RandomPolicy(seed=0)), robot2, steps=600, seed=0).run()
measured = robot2.observed_gridworld()
fit_now = False
fitted = cl.fit_crawler(measured, seed=0).sim if fit_now else cl.lessons.slippery_fit()
robot2.reset()
walk = cl.Experiment(cl.Agent(cl.Greedy(planned_on(fitted), seed=0)), robot2, steps=200, seed=0).run()
print(f"the fitted simulator's best gait: {cl.best_gait(fitted)}")
print(f"its plan on the slippery robot:  {walk.rewards[20:].mean():.2f} per step")
print(f"this robot made {int(robot2.move_counts.sum())} moves")
robot2.close()
other.stop()

# %% [markdown]
# Compare the two lines: the same planner, the same robot — only the simulator changed.
# Fitting does not make the simulator the robot (each move was read with noise, and the
# simulator's physics has limits), but it narrows the reality gap where it matters: in
# the gait the plan picks.

# %% [markdown]
# ## 7. The dashboard's robot switch
#
# The dashboard does all of this with one switch in its *Environment* tab:
# **Simulation | Virtual robot | Serial robot**. Switching keeps the Q-table, so what was
# learned in simulation is tried on the robot; the *Evaluate greedily* button sets a
# greedy policy with learning off, and the *Learning on* toggle switches learning back on.
# For a real crawler choose *Serial robot*, pick its port (`cl.list_ports()` lists them;
# on Linux `/dev/ttyUSB0`, on Windows `COM3`) and 19,200 baud, and press *Connect*. In
# code:
#
# ```python
# robot = cl.CrawlerRobot("/dev/ttyUSB0", baudrate=19200)
# ```
#
# Here the dashboard starts with the simulation-learned table, switches to the virtual
# robot, evaluates greedily for 200 moves, then learns for 1000.

# %% tags=["nbval-ignore-output"]
saved = cl.QTable.load(cl.lessons.scratch_folder() / "simulation_q.npz", env=sim)
dashboard = cl.ui.LearningDashboard(sim, Q=saved, epsilon=0.2, seed=0,
                                    virtual_options={"noise": 1.5, "seed": 0, "move_time": 0})
dashboard.use_environment("Virtual robot")
dashboard.evaluate_greedily()
dashboard.run(200)
dashboard.set_learning(True)
dashboard.set_policy("ε-greedy")
dashboard.run(1000)
dashboard

# %%
print("the dashboard is learning on:", dashboard.environments.kind)
print("its greedy gait on the robot:", cl.greedy_cycle(dashboard.Q, real, start=dashboard.env.state))
print("the dashboard's virtual robot made", int(dashboard.env.move_counts.sum()), "moves")
dashboard.use_environment("Simulation")   # disconnects the robot
print("back to:", dashboard.environments.kind)

# %% [markdown]
# ## What you have seen
#
# - A robot is just another environment: the same agent, policy and learner work on the
#   simulator, the virtual robot and the real one, over the same serial protocol.
# - A policy learned in a simulator fitted to the robot runs on the robot at once, with
#   learning off; learning on the robot from the simulator's values then beats starting
#   from scratch (the table over 40 seeds).
# - A simulator that does not fit the robot plans gaits that do not work there; fitting
#   it to the robot's measured table (`cl.fit_crawler`) narrows the reality gap.
#
# Next lesson: which learning algorithm learns the gait fastest?
