"""Target assignment: one target per agent, minimum total distance (``scipy.optimize.linear_sum_assignment``),
within teams.

An agent takes only targets of its own team (the mission's coalition groups each work their
own zone; the training tasks put everything in team 0). The assignment is solved again only
in the environments where something changed (a reset, a target reached, an agent leaving or
joining the pool, a team change), so the per-env loop runs over a handful of rows per step
rather than over the whole batch.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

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
    for b in np.flatnonzero(rows):
        kept = np.zeros(agent_team.shape[1], bool) if keep is None else keep[b]
        held = assignment[b, kept]
        assignment[b] = NO_ASSIGNMENT
        assignment[b, kept] = held
        agents = np.flatnonzero((agent_team[b] != NO_TEAM) & ~kept)
        open_targets = target_team[b] != NO_TEAM
        open_targets[held] = False
        targets = np.flatnonzero(open_targets)
        if agents.size == 0 or targets.size == 0:
            continue
        offset = target_pos[b, targets][None, :, :] - agent_pos[b, agents][:, None, :]
        cost = np.sqrt((offset**2).sum(-1))
        other_team = agent_team[b, agents][:, None] != target_team[b, targets][None, :]
        if other_team.all():
            continue
        # A cost no in-team solution reaches: the solver keeps cross-team pairs only where a
        # team has more agents than targets, and those pairs are dropped below.
        cost[other_team] = cost.max() * (1 + agents.size) + 1.0
        agent_rows, target_cols = linear_sum_assignment(cost)
        keep_pair = ~other_team[agent_rows, target_cols]
        assignment[b, agents[agent_rows[keep_pair]]] = targets[target_cols[keep_pair]]
