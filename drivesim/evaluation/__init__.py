"""Evaluation as a library: roll policies over towns × starts × episodes and tabulate them.

``evaluate_policies({label: PolicySpec})`` runs the grid (one env per cell) and returns
``{label: [EpisodeResult, ...]}``; :mod:`drivesim.evaluation.tables` turns those into a
pandas frame, the paper's table layout (rows policy × town, columns Start 1-4) and a
summary, as Markdown and CSV. ``drivesim-eval``, ``drivesim-train``'s final evaluation and
the expert tests all go through here; checkpoint policies come from
:func:`policies.evaluation.resolve_policy`.
"""
from drivesim.evaluation.rollout import (NO_SENSORS, EpisodeResult, Policy, PolicySpec, RandomPolicy, evaluate_grid,
                                         evaluate_policies, expert_policy, make_random_policy, run_episode)
from drivesim.evaluation.tables import cell_table, episode_frame, grid_table, summary_table, write_tables

__all__ = ["NO_SENSORS", "EpisodeResult", "Policy", "PolicySpec", "RandomPolicy", "evaluate_grid", "evaluate_policies",
           "expert_policy", "make_random_policy", "run_episode", "cell_table", "episode_frame", "grid_table",
           "summary_table", "write_tables"]
