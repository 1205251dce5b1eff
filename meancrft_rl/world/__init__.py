"""The numpy simulator: state, scenarios, physics, rewards and the training tasks. Nothing here imports torch."""

from .config import PhysicsConfig, RewardConfig, ScenarioConfig
from .simulator import StepOutcome, World
from .state import CARRIED, COLLISION_KINDS, FLYING, LOST, NO_ASSIGNMENT, NO_TEAM, WorldState
from .tasks import INFO_KEYS, Task, TaskStep, UAVTask, UGVTask

__all__ = [
    "CARRIED", "COLLISION_KINDS", "FLYING", "INFO_KEYS", "LOST", "NO_ASSIGNMENT", "NO_TEAM", "PhysicsConfig", "RewardConfig",
    "ScenarioConfig", "StepOutcome", "Task", "TaskStep", "UAVTask", "UGVTask", "World", "WorldState",
]
