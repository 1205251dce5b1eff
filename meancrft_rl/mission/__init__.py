"""The MEANCRFT mission: coalition orchestration over the world (numpy), its random worlds, its
baselines, low-level controllers, metrics and batched evaluation."""

from .config import METHODS, MethodConfig, MissionConfig, method
from .orchestrator import PHASES, Orchestrator
from .scenario import MissionScenarioConfig, generate_mission
from .task import DEFAULT_LAYOUTS, MissionTask

__all__ = ["DEFAULT_LAYOUTS", "METHODS", "MethodConfig", "MissionConfig", "MissionScenarioConfig", "MissionTask",
           "Orchestrator", "PHASES", "generate_mission", "method"]
