"""Training tasks over the world: what each group observes, its reward and when an episode ends.

One task per module over the hooks of :class:`~.base.Task`: ``UGVTask`` is the paper's UGV
training environment, ``UAVTask`` the UAV one. Observations and rewards are assembled in
:mod:`meancrft_rl.world.observation` and :mod:`meancrft_rl.world.rewards`.
"""

from .base import INFO_KEYS, Task, TaskStep
from .uav import UAVTask
from .ugv import UGVTask

__all__ = ["INFO_KEYS", "Task", "TaskStep", "UAVTask", "UGVTask"]
