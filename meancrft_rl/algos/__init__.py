"""Multi-agent algorithms behind a Stable-Baselines3-style API, learning with TorchRL losses.

The algorithms know TorchRL specs and keys, nothing of UAVs or UGVs: they train the agents of
one group of any TorchRL multi-agent environment (or PettingZoo ``ParallelEnv``).
"""

from .across import learn_across, whole_episode_batches
from .base import MultiAgentAlgorithm, algorithm_class, load_model
from .frozen import FrozenPolicy
from .groups import GroupSpec, as_torchrl_env, group_names
from .callbacks import (BaseCallback, CallbackList, CheckpointCallback, EvalCallback, LambdaCallback, MetricsLogger,
                        ProgressBarCallback, StopTrainingOnSuccessRate)
from .evaluation import evaluate_policy
from .maddpg import MADDPG, MADDPGConfig
from .mappo import MAPPO, MAPPOConfig

__all__ = [
    "BaseCallback", "CallbackList", "CheckpointCallback", "EvalCallback", "FrozenPolicy", "GroupSpec", "LambdaCallback",
    "MADDPG", "MADDPGConfig", "MAPPO", "MAPPOConfig", "MetricsLogger", "MultiAgentAlgorithm", "ProgressBarCallback",
    "StopTrainingOnSuccessRate", "algorithm_class", "as_torchrl_env", "evaluate_policy", "group_names", "learn_across",
    "load_model", "whole_episode_batches",
]
