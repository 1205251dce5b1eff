"""The one schedule the algorithms anneal with (learning rate, imitation weight, exploration noise)."""

from __future__ import annotations


def linear(start: float, end: float, frames_done: int, frames: int) -> float:
    """``start`` moved linearly to ``end`` over the first ``frames`` collected frames, then ``end``."""
    return start + (end - start) * min(frames_done / frames, 1.0)
