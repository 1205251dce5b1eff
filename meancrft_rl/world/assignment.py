"""Target assignment: one target per agent, minimum total distance (``scipy.optimize.linear_sum_assignment``),
within teams.

An agent takes only targets of its own team (the mission's coalition groups each work their
own zone; the training tasks put everything in team 0). The assignment is solved again only
in the environments where something changed (a reset, a target reached, an agent leaving or
joining the pool, a team change). The cost matrices of all those envs are built in one
vectorised pass; the loop over envs only calls the solver.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

from .geometry import pairwise
from .state import NO_ASSIGNMENT, NO_TEAM


def assign_targets(
    agent_pos: np.ndarray,
    agent_team: np.ndarray,
    target_pos: np.ndarray,
    target_team: np.ndarray,
    assignment: np.ndarray,
    rows: np.ndarray,
    keep: Optional[np.ndarray] = None,
) -> None:
    """Re-solve the assignment in place for the envs selected by ``rows`` (bool ``[B]``).

    ``agent_team [B, N]`` is the team of each agent that may take a target (``NO_TEAM`` for
    the others), ``target_team [B, M]`` the team that may take each target (``NO_TEAM``: none).
    Agents marked in ``keep [B, N]`` hold on to their current target; every other agent gets a
    distinct remaining target of its team while they last, the rest ``NO_ASSIGNMENT``.
    """
    rows = np.flatnonzero(rows)
    if rows.size == 0:
        return
    kept = np.zeros((rows.size, agent_team.shape[1]), bool) if keep is None else keep[rows] & (assignment[rows] >= 0)
    held = np.where(kept, assignment[rows], NO_ASSIGNMENT)
    assignment[rows] = held
    agent_team, target_team = np.where(kept, NO_TEAM, agent_team[rows]), target_team[rows].copy()
    held_row, held_agent = np.nonzero(kept)
    target_team[held_row, held[held_row, held_agent]] = NO_TEAM  # a held target is taken
    agent_open, target_open = agent_team != NO_TEAM, target_team != NO_TEAM
    same_team = agent_team[:, :, None] == target_team[:, None, :]
    may_take = same_team & agent_open[:, :, None] & target_open[:, None, :]  # [rows, N, M]
    solvable = np.flatnonzero(may_take.any(axis=(1, 2)))
    if solvable.size == 0:
        return
    distance = pairwise(agent_pos[rows[solvable]], target_pos[rows[solvable]])[1]
    # Envs where every agent may take every target (the training tasks' usual case) hand the whole
    # matrix to the solver: no index bookkeeping, and the same matrix the general path builds.
    everyone = may_take.all(axis=(1, 2))[solvable]
    for k, i in enumerate(solvable):
        if everyone[k]:
            agent_rows, target_cols = linear_sum_assignment(distance[k])
            assignment[rows[i], agent_rows] = target_cols
            continue
        # The solver sees only the open agents and targets of this env (its tie-breaking, hence
        # which of two equally near UAVs aboard one UGV takes a target, depends on the matrix).
        agents, targets = np.flatnonzero(agent_open[i]), np.flatnonzero(target_open[i])
        pick = np.ix_(agents, targets)
        cost, other_team = distance[k][pick], ~same_team[i][pick]
        if other_team.any():
            # A cost no in-team solution reaches: the solver keeps cross-team pairs only where a
            # team has more agents than targets, and those pairs are dropped below.
            cost[other_team] = cost.max() * (1 + agents.size) + 1.0
        agent_rows, target_cols = linear_sum_assignment(cost)
        keep_pair = ~other_team[agent_rows, target_cols]
        assignment[rows[i], agents[agent_rows[keep_pair]]] = targets[target_cols[keep_pair]]
