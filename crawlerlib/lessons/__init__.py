"""Lessons: the checks that give students feedback on their exercises.

Each ``check_*`` function calls the student's function on cases chosen to catch
the classic bugs and prints what was expected, what came out and a hint; it
returns a :class:`Verdict`, true when the function is right. The helpers print
the lessons' tables and pictures (:mod:`.text`, :mod:`.pictures`) and summarise
experiments over seeds (:mod:`.experiments`). The notebook-building tools for
authors are in :mod:`crawlerlib.lessons.authoring`.
"""

from crawlerlib.lessons.checks import (
    Verdict,
    check_answer,
    check_bellman_sweep,
    check_cycle_value,
    check_epsilon_greedy,
    check_gait,
    check_greedy_action,
    check_linear_value,
    check_parse_reply,
    check_sarsa_update,
    check_smallest_gamma,
    check_softmax,
    check_state_index,
    check_td_update,
)
from crawlerlib.lessons.experiments import (
    episode_lengths,
    finite,
    progress,
    race_mean,
    race_table,
    scratch_folder,
    summary,
    sweep_table,
)
from crawlerlib.lessons.fitted import slippery_fit
from crawlerlib.lessons.floor_check import check_floor_settings
from crawlerlib.lessons.floors import (
    FloorRuns,
    changing_floors,
    exploration_table,
    floor_table,
    slippery_floor,
    spread,
    subset,
)
from crawlerlib.lessons.loop_check import check_learning_loop, reference_learn, reference_walk
from crawlerlib.lessons.model_check import check_reward_model
from crawlerlib.lessons.optimism_check import check_initial_value, optimism_experiment, optimism_table
from crawlerlib.lessons.pictures import (
    Picture,
    filmstrip,
    line_picture,
    robot_picture,
    surface_plot,
    table_picture,
    tile,
)
from crawlerlib.lessons.race import (
    RACERS,
    band,
    check_ranking,
    cliff_world,
    greedy_path_row,
    model_based_runs,
    prior_entry,
    race_summary,
    ranking,
    td_entry,
    tune,
)
from crawlerlib.lessons.text import cycle_reward, move_between, policy_grid, reward_table, value_grid
from crawlerlib.lessons.trainer import DEMONSTRATION, demonstrated
