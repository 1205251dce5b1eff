"""The MEANCRFT mission: coalition orchestration over the world (numpy), its baselines,
low-level controllers, metrics and batched evaluation."""

from .config import METHODS, MethodConfig, MissionConfig, method
from .orchestrator import PHASES, Orchestrator
from .task import DEFAULT_LAYOUTS, MissionTask

__all__ = ["DEFAULT_LAYOUTS", "METHODS", "MethodConfig", "MissionConfig", "MissionTask", "Orchestrator", "PHASES", "method"]
