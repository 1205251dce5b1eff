"""The checks every config of the library runs on its fields, so that a bad value is a
``ValueError`` naming the field, in one wording, before anything is built. Plain Python: the
world, the mission and the algorithms use it alike.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Iterable, Optional

__all__ = ["check_bool", "check_choice", "check_layers", "check_number", "check_optional", "is_real"]


def is_real(value) -> bool:
    """A real number (numpy scalars included), not a bool: ``True`` as a count or a length is a mistake."""
    return isinstance(value, Real) and not isinstance(value, bool)


def check_number(name: str, value, *, integer: bool = False, positive: bool = False, minimum=None,
                 maximum=None, below=None):
    """Return ``value`` if it is a finite real number (an integer with ``integer``), ``> 0`` with
    ``positive``, ``>= minimum``, ``<= maximum`` and ``< below`` where given; else raise a
    ``ValueError`` naming ``name``."""
    kind = "integer" if integer else "finite number"
    need = f"a positive {kind}" if positive else ("an " if integer else "a ") + kind
    bounds = [f"{op} {bound}" for op, bound in ((">=", minimum), ("<=", maximum), ("<", below)) if bound is not None]
    if bounds:
        need += " " + " and ".join(bounds)
    ok = is_real(value) and (isinstance(value, Integral) or (not integer and math.isfinite(value)))
    ok = ok and (not positive or value > 0) and (minimum is None or value >= minimum)
    ok = ok and (maximum is None or value <= maximum) and (below is None or value < below)
    if not ok:
        raise ValueError(f"{name} must be {need}, got {value!r}")
    return value


def check_bool(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return value


def check_choice(name: str, value, choices: Iterable[Any]) -> Any:
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def check_layers(name: str, value) -> tuple[int, ...]:
    """A non-empty sequence of positive layer widths."""
    if (not isinstance(value, (tuple, list)) or not value
            or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in value)):
        raise ValueError(f"{name} must be a non-empty sequence of positive layer widths, got {value!r}")
    return tuple(value)


def check_optional(name: str, value, **bounds) -> Optional[float]:
    """``None``, or a number as :func:`check_number` checks it."""
    return None if value is None else check_number(name, value, **bounds)
