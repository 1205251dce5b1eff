"""Low-level controllers of a mission: what turns a group's observations into actions.

A controller is a callable ``observation [B, n, obs_dim] -> action [B, n, 2]`` (numpy). The
mission runs with trained models (:class:`ModelController`) or the scripted potential-field
controller (:class:`ScriptedController`), so every comparison can show learned against
scripted navigation.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..policies.scripted import scripted_actions
from ..world.observation import ObservationLayout

Controller = Callable[[np.ndarray], np.ndarray]


class ScriptedController:
    """The scripted go-to-target controller on a group's observation layout."""

    def __init__(self, layout: ObservationLayout, clearance_range: float):
        self.layout, self.clearance_range = layout, clearance_range

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        return scripted_actions(observation, self.layout, self.clearance_range)


class ModelController:
    """A trained MADDPG or MAPPO model acting deterministically on any number of agents.

    The model was trained with ``n`` agents; the mission's agents are fed in blocks of ``n``
    (the last block padded by repeating agents), so agent ``i`` acts through the model's agent
    slot ``i mod n``: exact for a shared policy, and per-agent actors keep their own weights.
    """

    def __init__(self, model):
        if getattr(model.config, "recurrent", False):
            # The mission feeds policies arrays, which cannot carry a GRU's hidden state.
            raise ValueError(f"the {model.group} model is recurrent (GRU MAPPO); the mission controllers run "
                             "feed-forward models only")
        self.model = model
        self.n_agents = model.spec.n_agents
        self.observation_dim = model.spec.observation_dim

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        B, n, dim = observation.shape
        if dim != self.observation_dim:
            raise ValueError(f"the {self.model.group} model was trained on observations of size {self.observation_dim}, "
                             f"the mission gives {dim}: build the mission with the layouts of its training env")
        blocks = -(-n // self.n_agents)
        index = np.arange(blocks * self.n_agents) % n
        batch = observation[:, index].reshape(B * blocks, self.n_agents, dim)
        action = self.model.predict(batch, deterministic=True)
        return action.reshape(B, blocks * self.n_agents, -1)[:, :n]
