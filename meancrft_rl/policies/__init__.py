"""Policies that need no training (a scripted potential-field controller)."""

from .scripted import PotentialField, ScriptedPolicy, scripted_actions

__all__ = ["PotentialField", "ScriptedPolicy", "scripted_actions"]
