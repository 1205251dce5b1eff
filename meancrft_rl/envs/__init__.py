"""TorchRL environments (a thin boundary over :mod:`meancrft_rl.world`), demos, PettingZoo adapter, rendering."""

from .base import MultiGroupEnv
from .mission import MissionEnv
from .demos import load_demos, record_ugv_demos, save_demos
from .uav import UAVEnv
from .ugv import UGVEnv

__all__ = ["MissionEnv", "MultiGroupEnv", "UAVEnv", "UGVEnv", "load_demos", "record_ugv_demos", "save_demos"]
