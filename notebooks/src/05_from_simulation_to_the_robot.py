"""Lesson 05 source (percent format): built into notebooks/solutions/05_from_simulation_to_the_robot.ipynb."""

# %% [markdown]
# # Lesson 05 — From simulation to the robot
#
# **Time:** about 60 minutes.
#
# **You will**
# - learn a gait in the simulator;
# - talk to a robot over a serial line: read its replies byte by byte;
# - run the simulation-learned policy on the robot **greedily, with learning off** — and
#   see how much of it survives the move to the real thing;
# - switch learning on and let the robot improve on its own body;
# - do the same with the dashboard's environment switch.
#
# No hardware needed: a **virtual robot** answers the paper's serial protocol byte for
# byte, exactly as the crawler's radio module does — here on a local network port
# (`socket://127.0.0.1:…`, which the serial driver opens like a port, on every operating
# system; `python -m crawlerlib.robot.virtual` in a terminal serves it on a real
# pseudo-terminal device such as `/dev/pts/3` instead). Its body is the table recorded from the paper's real robot, so it
# behaves like the real one — not like our simulator. With a real crawler, replace the
# virtual robot's address by the robot's port (see section 6).

# %%
import crawlerlib as cl

sim = cl.CrawlerSim(noise=1.0)
print("simulator's best gait:", cl.best_gait(sim))

# %% [markdown]
# ## 1. Learn in simulation
#
# Learning on a robot is slow (every move takes the servos about 0.1 s) and wears it out,
# so we learn in simulation first: the settings of lesson 03 (α = 0.5, γ = 0.9,
# ε = 0.2), 2000 simulated steps — a fraction of a second here, more than three minutes
# on the real robot.

# %% tags=["nbval-ignore-output"]
Q = cl.QTable(sim)
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.2, seed=0))
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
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
# Start the virtual robot (in a background thread, on a free port of this computer;
# `move_time=0` makes its moves instant for this notebook — the hardware takes about
# 0.1 s) and connect
# `cl.CrawlerRobot`, the Gymnasium environment that speaks the protocol. It is a normal
# environment, like the simulator: `reset`, `step`, `valid_actions`…

# %%
virtual = cl.VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, seed=0).start()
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
real = cl.recorded_robot()    # the table the virtual robot's body is made of
print(f"in simulation this gait earned {sim_gait.reward_per_step:.2f} per step")
print(f"on the robot, greedy, learning off: {evaluation.rewards[20:].mean():.2f} per step")
print("on the robot it walks:", cl.greedy_cycle(Q, real, start=robot.state))
print("the robot's own best gait:", cl.best_gait(real))

# %% [markdown]
# The robot walks the simulator's gait — and goes **backwards**. The gait that was best
# in simulation presses down in column D and lifts the arm in column E; on this robot
# lifting from E4 costs 30 ticks (lesson 01 saw the same). The simulator is a model, and
# no model is the robot: the *reality gap*. So: keep learning, on the robot.
#
# ## 5. Learning on the robot
#
# Same Q-table, now with a learner attached and a little exploration (ε = 0.2),
# 2000 moves (about 3.5 minutes on the hardware).

# %% tags=["nbval-ignore-output"]
agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.2, seed=0))
agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
on_robot = cl.Experiment(agent, robot, steps=2000, seed=0, progress=True).run()

# %%
print("after learning on the robot it walks:", cl.greedy_cycle(Q, real, start=robot.state))
print(f"reward per step, first 300 moves: {on_robot.rewards[:300].mean():.2f}, "
      f"last 300: {on_robot.rewards[-300:].mean():.2f} (ε = 0.2 still explores)")
ax = cl.plots.reward_per_step(on_robot.rewards, window=50, best=cl.best_gait(real).reward_per_step)

# %% [markdown]
# The robot unlearned the backward gait: the TD errors of its moves were negative, their
# values fell, and it found a gait that works on its own body. Did the simulator's values
# help, compared with starting from zero? One run cannot say; 40 seeds can (`batch_run`
# on the robot's table, which is what the virtual robot is made of):

# %%
learned = cl.batch_run(sim, "q_learning", seeds=40, steps=2000, alpha=0.5, gamma=0.9, epsilon=0.2)
from_sim = [cl.batch_run(real, "q_learning", seeds=[seed], steps=2000, alpha=0.5, gamma=0.9,
                         epsilon=0.2, Q0=learned.Q[seed]).holds_best()[0] for seed in range(40)]
from_zero = cl.batch_run(real, "q_learning", seeds=40, steps=2000, alpha=0.5, gamma=0.9,
                         epsilon=0.2).holds_best()
print(f"best gait on the robot after 2000 moves: from the simulator's values in "
      f"{sum(from_sim)} of 40 runs, from zero in {sum(from_zero)} of 40")

# %% [markdown]
# Hardly a difference: the simulator's values taught the robot *that* pressing down and
# stroking on the ground pay, but its gait is wrong for this body, and unlearning it costs
# about as much as learning from scratch. A simulator helps as much as it resembles the
# robot — calibrating it on a measured table (lesson 01) is what narrows the gap.
#
# The robot also kept a record of every reward it reported — its own reward table, like
# the Teachingbox editor filled in live:

# %%
print(cl.lessons.reward_table(robot.observed_gridworld()))

# %% [markdown]
# Always close the port when done (the next program that wants the robot needs it):

# %%
robot.close()
virtual.stop()
print("closed")

# %% [markdown]
# ## 6. The dashboard's robot switch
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
# robot, evaluates greedily for 200 moves, then learns for 2000.

# %% tags=["nbval-ignore-output"]
saved = cl.QTable.load(cl.lessons.scratch_folder() / "simulation_q.npz", env=sim)
dashboard = cl.ui.LearningDashboard(sim, Q=saved, epsilon=0.2, seed=0,
                                    virtual_options={"world": cl.recorded_robot(), "move_time": 0})
dashboard.use_environment("Virtual robot")
dashboard.evaluate_greedily()
dashboard.run(200)
dashboard.set_learning(True)
dashboard.set_policy("ε-greedy")
dashboard.run(2000)
dashboard

# %%
print("the dashboard is learning on:", dashboard.environments.kind)
print("its greedy gait on the robot:", cl.greedy_cycle(dashboard.Q, real, start=dashboard.env.state))
dashboard.use_environment("Simulation")   # disconnects the robot
print("back to:", dashboard.environments.kind)

# %% [markdown]
# ## What you have seen
#
# - A robot is just another environment: the same agent, policy and learner work on the
#   simulator, the virtual robot and the real one, over the same serial protocol.
# - A policy learned in simulation runs on the robot at once — and here walks backwards:
#   the reality gap.
# - Learning on the robot corrects it; with a simulator this different from the robot,
#   starting from its values is hardly better than starting from zero.
#
# Next lesson: which learning algorithm learns the gait fastest?
