"""meancrft_rl: UAV-UGV coalitions after the MEANCRFT paper, on TorchRL.

``from meancrft_rl import MADDPG, MAPPO, UGVEnv, UAVEnv, evaluate_policy``. The names are
loaded on first use, so ``import meancrft_rl.world`` or ``meancrft_rl.zoning`` stays free of
torch.
"""

import os
from importlib import import_module

# A rollout stacks its steps into fresh tensors of hundreds of MB; backed by 4 KB pages, faulting
# them in costs more than the copy (docs/benchmarks.md, "Where a step's time goes"). PyTorch backs
# CPU buffers of 2 MB and more with transparent huge pages when this variable is set before its
# first allocation. Set it to 0 before importing meancrft_rl to opt out.
os.environ.setdefault("THP_MEM_ALLOC_ENABLE", "1")

__version__ = "0.1.0"

_EXPORTS = {
    "MADDPG": "meancrft_rl.algos", "MAPPO": "meancrft_rl.algos", "evaluate_policy": "meancrft_rl.algos",
    "UGVEnv": "meancrft_rl.envs", "UAVEnv": "meancrft_rl.envs", "MissionEnv": "meancrft_rl.envs",
    "MissionConfig": "meancrft_rl.mission", "evaluate_methods": "meancrft_rl.mission.evaluate", "ScriptedPolicy": "meancrft_rl.policies",
    "assign_zones": "meancrft_rl.zoning",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'meancrft_rl' has no attribute {name!r}")
