"""Target assignment: one target per agent, minimum total distance (``scipy.optimize.linear_sum_assignment``).

The assignment is solved again only in the environments where something changed (a reset,
a target reached, an agent leaving or joining the pool), so the per-env loop runs over a
handful of rows per step rather than over the whole batch.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .state import NO_ASSIGNMENT


def assign_targets(
    agent_pos: np.ndarray,
    agent_free: np.ndarray,
    target_pos: np.ndarray,
    target_free: np.ndarray,
    assignment: np.ndarray,
    rows: np.ndarray,
) -> None:
    """Re-solve the assignment in place for the envs selected by ``rows`` (bool ``[B]``).

    ``agent_free [B, N]`` marks agents that may take a target, ``target_free [B, M]`` targets
    that may be taken. Each free agent gets a distinct free target while targets last; the
    others (and every agent that is not free) get ``NO_ASSIGNMENT``.
    """
    for b in np.flatnonzero(rows):
        assignment[b] = NO_ASSIGNMENT
        agents = np.flatnonzero(agent_free[b])
        targets = np.flatnonzero(target_free[b])
        if agents.size == 0 or targets.size == 0:
            continue
        offset = target_pos[b, targets][None, :, :] - agent_pos[b, agents][:, None, :]
        cost = np.sqrt((offset**2).sum(-1))
        agent_rows, target_cols = linear_sum_assignment(cost)
        assignment[b, agents[agent_rows]] = targets[target_cols]
