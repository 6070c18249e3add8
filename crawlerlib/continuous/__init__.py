"""Beyond the grid: continuous problems learned with features (lesson 07).

The mountain car and pole balancing, two feature maps (tile coding and radial
basis functions), linear action values over them, and semi-gradient SARSA(λ)
and Q-learning, all on the same Agent / Experiment / observer API as the
tabular lessons::

    env = cl.MountainCar()
    Q = cl.LinearQ(cl.TileCoder(env.low, env.high, tilings=8, tiles=8), n_actions=3)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0))
    agent.add_observer(cl.LinearSarsaLambda(Q, alpha=0.5 / 8, lam=0.9))
    cl.Experiment(agent, env, episodes=100, steps=5000, seed=1).run()

Only numpy and gymnasium are imported.
"""

from crawlerlib.continuous import render  # the pictures: cl.continuous.render.tile_coding_svg(...)
from crawlerlib.continuous.features import FeatureMap, RBFFeatures, TileCoder
from crawlerlib.continuous.linear import LinearQ, LinearQLearning, LinearSarsaLambda
from crawlerlib.continuous.mountain_car import MountainCar, mountain_car_step
from crawlerlib.continuous.pole import PoleBalance, cart_pole_step

__all__ = [
    "FeatureMap",
    "LinearQ",
    "LinearQLearning",
    "LinearSarsaLambda",
    "MountainCar",
    "PoleBalance",
    "RBFFeatures",
    "TileCoder",
    "cart_pole_step",
    "mountain_car_step",
    "render",
]
