"""``MissionEnv``: the combined environment (paper section 5) as a TorchRL ``EnvBase``."""

from __future__ import annotations

from typing import Optional, Union

from ..mission import MethodConfig, MissionConfig, MissionTask
from ..world import RewardConfig
from ..world.observation import ObservationLayout
from .base import MultiGroupEnv


class MissionEnv(MultiGroupEnv):
    """Whole missions: zoning, coalitions travelling zone to zone, UAV deployment and landing.

    Groups ``"ugv"`` and ``"uav"`` both act, through the observation layouts of their training
    environments (``layouts``; default those of ``UGVEnv()`` and ``UAVEnv()``), so trained
    policies plug in unchanged. The orchestration state is in ``("info", ...)``: ``ugv_phase``
    (0 travel, 1 work, 2 done), ``ugv_zone``, ``ugv_target``, ``uav_target``, ``zones_total``,
    ``zones_clear``. Terminated when every zone is clear; truncated at ``config.max_steps``;
    ``("info", "success")`` is task completion (every target reached, every UAV landed).

    Parameters
    ----------
    config: world preset, zone radius, ``K`` coalitions per zone, step limit.
    method: a name of :data:`~meancrft_rl.mission.METHODS` (``"meancrft"``, ``"meancrft_plus"``, ``"iadrl"``, ``"no_zones"``), ``"meancrft+<switch>+..."`` or a :class:`MethodConfig`.
    num_envs, seed: batch size and seed of the scenario generator.
    """

    def __init__(self, config: Optional[MissionConfig] = None, method: Union[str, MethodConfig] = "meancrft",
                 num_envs: int = 1, seed: int = 0, reward: Optional[RewardConfig] = None,
                 layouts: Optional[dict[str, ObservationLayout]] = None, device: str = "cpu"):
        task = MissionTask(config or MissionConfig(), method, num_envs=num_envs, seed=seed, reward=reward, layouts=layouts)
        super().__init__(task, device)
