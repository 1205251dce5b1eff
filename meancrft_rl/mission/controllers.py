"""Low-level controllers of a mission: what turns a group's observations into actions.

A controller is a callable ``observation [B, n, obs_dim] -> action [B, n, 2]`` (numpy). The
mission runs with trained models (:class:`ModelController`) or the scripted potential-field
controller (:class:`ScriptedController`), so every comparison can show learned against
scripted navigation. :class:`StallRecovery` puts the two together: the trained model drives,
and the scripted controller takes over a vehicle that has stopped getting anywhere. A
controller that keeps state per env also has ``keep(mask)``, which the rollout calls when
finished episodes leave the batch.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np
import torch
from tensordict import TensorDict

from ..algos.checkpoint import layout_blocks, layout_difference
from ..algos.recurrent import hidden_keys
from ..policies.scripted import scripted_actions
from ..world.observation import ObservationLayout

Controller = Callable[[np.ndarray], np.ndarray]


class ScriptedController:
    """The scripted go-to-target controller on a group's observation layout."""

    def __init__(self, layout: ObservationLayout):
        self.layout = layout

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        return scripted_actions(observation, self.layout)


class StallRecovery:
    """``primary`` drives; an agent that stalls is driven by ``fallback`` for a while.

    An agent *stalls* when it holds a goal (the ``has_target`` flag of its assigned-target
    block) and its moves over the last ``window`` steps add up to less than ``metres``. The
    moves are read off its own observation: the own-velocity block is the last step's velocity
    divided by ``max_speed`` (``dt`` seconds per step). A stalled agent is handed to ``fallback``
    for the next ``hold`` steps, then back to ``primary``, whose stall is judged again only on
    ``window`` moves of its own. With the scripted controller as the fallback this is a recovery
    behaviour for the learned UGVs' one remaining failure: standing in front of a narrow pass
    between an obstacle and rough terrain (``docs/benchmarks.md``).
    """

    def __init__(self, primary: Controller, fallback: Controller, layout: ObservationLayout, max_speed: float,
                 dt: float, window: int = 10, metres: float = 2.0, hold: int = 10):
        for name, value in (("window", window), ("hold", hold)):
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"StallRecovery.{name} must be an integer >= 1, got {value!r}")
        if not metres > 0:
            raise ValueError(f"StallRecovery.metres must be > 0, got {metres!r}")
        self.primary, self.fallback = primary, fallback
        self.velocity, self.goal = layout.slice("self_velocity"), layout["assigned_target"]
        self.metres_per_unit = max_speed * dt
        self.window, self.metres, self.hold = window, metres, hold
        self.moves = None  # [window, B, n, 2] the last window moves (metres), a ring over steps
        self.steps = 0  # calls so far: the ring's write position is steps % window
        self.seen = None  # [B, n] moves of primary control in each agent's window
        self.left = None  # [B, n] fallback steps still to go

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        B, n = observation.shape[:2]
        if self.moves is None:
            self.moves = np.zeros((self.window, B, n, 2))
            # -1: an observation shows the move of the step before it; the first one shows none.
            self.seen, self.left = np.full((B, n), -1, np.int64), np.zeros((B, n), np.int64)
        self.moves[self.steps % self.window] = observation[..., self.velocity] * self.metres_per_unit
        self.steps += 1
        self.seen += 1
        has_goal = observation[..., self.goal.start + self.goal.fields.index("has_target")] > 0.5
        moved = np.linalg.norm(self.moves.sum(axis=0), axis=-1)
        stalled = has_goal & (self.seen >= self.window) & (moved < self.metres) & (self.left == 0)
        self.left[stalled] = self.hold
        recovering = self.left > 0
        self.left[recovering] -= 1
        self.seen[recovering] = -1  # the next observation still shows the fallback's move
        action = self.primary(observation)
        if recovering.any():
            action = np.where(recovering[..., None], self.fallback(observation), action)
        return action

    def keep(self, mask: np.ndarray) -> None:
        """Keep the state of the envs in ``mask`` only (finished episodes left the batch)."""
        if self.moves is not None:
            self.moves, self.seen, self.left = self.moves[:, mask], self.seen[mask], self.left[mask]
        for controller in (self.primary, self.fallback):
            if hasattr(controller, "keep"):
                controller.keep(mask)


class ModelController:
    """A trained MADDPG or MAPPO model acting deterministically on any number of agents.

    A count-invariant model (``network="set"``) reads the mission's ``layout`` and acts for all of
    its agents at once. Otherwise the model was trained with ``n`` agents; the mission's agents are fed in blocks of ``n``
    (the last block padded by repeating agents), so agent ``i`` acts through the model's agent
    slot ``i mod n``: exact for a shared policy, and per-agent actors keep their own weights.
    A recurrent (GRU) model keeps each block's hidden state from call to call, starting at zero
    on the first; ``keep(mask)`` drops the states of finished episodes with them. A feed-forward
    model gives zero actions, without a forward pass, in envs whose observations are all zero.
    """

    def __init__(self, model, layout: Optional[ObservationLayout] = None):
        self.model = model
        if getattr(model, "count_invariant", False) and layout is not None:
            model.use_observation_layout(layout)  # refuses a layout of other scales
        elif layout is not None:
            difference = layout_difference(getattr(model, "observation_layout", None), layout_blocks(layout))
            if difference:
                raise ValueError(f"the {model.group} model cannot act in this mission: {difference}")
        # A count-invariant model acts for all of the mission's agents at once.
        self.n_agents = None if getattr(model, "count_invariant", False) else model.spec.n_agents
        self.observation_dim = model.spec.observation_dim
        self.hidden_key = hidden_keys(model.group)[0] if getattr(model.config, "recurrent", False) else None
        self.hidden = None  # [B, blocks, n, layers, H] of a recurrent model once it has acted

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        B, n, dim = observation.shape
        if dim != self.observation_dim:
            raise ValueError(f"the {self.model.group} model was trained on observations of size {self.observation_dim}, "
                             f"the mission gives {dim}: build the mission with the layouts of its training env")
        if self.hidden_key is None:
            # The mission leaves the observations of a group that does not act in an env at zero
            # (carried UAVs, MissionTask._observe_uav), and ignores its actions: no need to run the
            # network there. (A recurrent model runs everywhere: its hidden state moves on.)
            acting = observation.any(axis=(1, 2))
            action = np.zeros((B, n, self.model.spec.action_dim), dtype=np.float32)
            if acting.any():
                action[acting] = self._actions(observation[acting])
            return action
        return self._actions(observation)

    def _actions(self, observation: np.ndarray) -> np.ndarray:
        B, n, dim = observation.shape
        if self.n_agents is None:
            return self.model.predict(observation, deterministic=True)
        blocks = -(-n // self.n_agents)
        index = np.arange(blocks * self.n_agents) % n
        batch = observation[:, index].reshape(B * blocks, self.n_agents, dim)
        if self.hidden_key is None:
            action = self.model.predict(batch, deterministic=True)
        else:
            action = self._recurrent_actions(batch, B, blocks)
        return action.reshape(B, blocks * self.n_agents, -1)[:, :n]

    def _recurrent_actions(self, batch: np.ndarray, B: int, blocks: int) -> np.ndarray:
        model, group = self.model, self.model.group
        device = model.device
        obs = torch.as_tensor(batch, dtype=torch.float32, device=device)
        td = TensorDict({group: TensorDict({"observation": obs}, batch_size=obs.shape[:2])}, batch_size=obs.shape[:1],
                        device=device)
        if self.hidden is not None:
            td.set(self.hidden_key, self.hidden.flatten(0, 1))
        with torch.no_grad():
            out = model.predict(td, deterministic=True)
        hidden = out.get(("next", self.hidden_key))
        self.hidden = hidden.reshape(B, blocks, *hidden.shape[1:])
        return out.get((group, "action")).cpu().numpy()

    def keep(self, mask: np.ndarray) -> None:
        """Keep the hidden states of the envs in ``mask`` only (finished episodes left the batch)."""
        if self.hidden is not None:
            self.hidden = self.hidden[torch.as_tensor(mask, device=self.hidden.device)]
