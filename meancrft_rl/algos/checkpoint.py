"""Reading checkpoints safely and checking that they fit an environment.

Checkpoints are ``torch.save`` files of tensors and plain Python values, read with
``torch.load(weights_only=True)``: loading one never runs code from the file. A checkpoint
records the observation layout of its group (block names, slots, fields and the metres per unit
of each block's distances) where the environment describes one (``env.observation_layout(group)``),
so a model is never loaded into an environment whose observation columns mean something else,
even when the sizes agree. Checkpoints written before the scales were recorded are not checked
for them.

Environments that expose ``random_state()`` and ``set_random_state(state)`` (the library's
``MultiGroupEnv`` does) have their random state saved with the model and restored on load,
which makes a resumed run continue exactly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

import torch
from torchrl.envs import EnvBase

from ..io import PathType
from .groups import GroupSpec

FORMAT_VERSION = 2
REQUIRED_KEYS = ("format_version", "algorithm", "config", "group", "spec", "observation_layout", "seed",
                 "num_timesteps", "num_updates", "parameters", "torch_rng_state", "env_random_state", "extra")

Layout = Optional[list]
"""``[{"name": str, "slots": int, "fields": [str, ...], "scale": float | None}, ...]`` in column
order, or ``None``."""


SCALE_HINT = (" (the scales are PhysicsConfig.sensing_range and clearance_range, env.physics in the configs: "
              "give the environment the model's)")


def read_torch_file(path: PathType, what: str, device="cpu") -> Any:
    """``torch.load(path, weights_only=True)``; a missing, truncated or foreign file (one that
    would need code to unpickle included) is a ``ValueError`` naming ``what`` was expected."""
    if not Path(path).is_file():
        raise ValueError(f"no {what} at {path}")
    try:
        return torch.load(path, map_location=device, weights_only=True)
    except Exception as error:  # pickle, zip and torch errors alike
        raise ValueError(f"cannot read a {what} from {path}: {type(error).__name__}: {error}") from error


def read_checkpoint(path: PathType, device="cpu") -> dict:
    """The payload of a model checkpoint, its format and entries checked."""
    payload = read_torch_file(path, "checkpoint", device)
    if not isinstance(payload, dict) or "algorithm" not in payload:
        raise ValueError(f"{path} is not a meancrft_rl checkpoint")
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise ValueError(f"{path} has checkpoint format_version {version!r}; this version of meancrft_rl reads "
                         f"format_version {FORMAT_VERSION} only")
    missing = [k for k in REQUIRED_KEYS if k not in payload]
    if missing:
        raise ValueError(f"the checkpoint {path} lacks {missing}")
    if not isinstance(payload["spec"], dict):
        raise ValueError(f"the checkpoint {path} has no spec")
    try:
        GroupSpec(**payload["spec"])
    except TypeError as error:
        raise ValueError(f"the checkpoint {path} has a malformed spec {payload['spec']!r}") from error
    if not isinstance(payload["parameters"], dict) or not payload["parameters"]:
        raise ValueError(f"the checkpoint {path} holds no parameters")
    return payload


def _base(env: EnvBase) -> EnvBase:
    while hasattr(env, "base_env"):  # TransformedEnv
        env = env.base_env
    return env


def layout_signature(env: Optional[EnvBase], group: str) -> Layout:
    """The group's observation layout as plain data, or ``None`` when the env describes none."""
    describe = getattr(_base(env), "observation_layout", None) if env is not None else None
    return None if describe is None else layout_blocks(describe(group))


def layout_blocks(layout) -> Layout:
    """Plain data of a layout object whose ``blocks`` have a ``name``, ``slots``, ``fields`` and ``scale``."""
    return [{"name": b.name, "slots": int(b.slots), "fields": list(b.fields),
             "scale": None if b.scale is None else float(b.scale)} for b in layout.blocks]


def _same_block(a: Optional[dict], b: Optional[dict]) -> bool:
    """Whether two blocks agree; a block recorded without a scale (an older checkpoint) agrees on any."""
    if a is None or b is None:
        return a is b
    if "scale" not in a or "scale" not in b:
        a, b = ({k: v for k, v in block.items() if k != "scale"} for block in (a, b))
    return a == b


def layout_difference(saved: Layout, current: Layout) -> Optional[str]:
    """The first block where two layouts differ, in words; ``None`` when they agree (or one is unknown)."""
    if saved is None or current is None:
        return None
    for i in range(max(len(saved), len(current))):
        a = saved[i] if i < len(saved) else None
        b = current[i] if i < len(current) else None
        if not _same_block(a, b):
            def describe(block):
                if block is None:
                    return "nothing"
                scale = "" if block.get("scale") is None else f", {block['scale']:g} m per unit"
                return f"{block['name']!r} ({block['slots']} x {block['fields']}{scale})"
            same_but_scale = a is not None and b is not None and _same_block(dict(a, scale=None), dict(b, scale=None))
            hint = SCALE_HINT if same_but_scale else ""
            return f"observation block {i}: model has {describe(a)}, environment has {describe(b)}{hint}"
    return None


def scale_difference(saved: Layout, current: Layout) -> Optional[str]:
    """The first block, by name, whose distances ``saved`` and ``current`` scale differently, in
    words; ``None`` when they agree (or a scale is unknown)."""
    scales = {b["name"]: b.get("scale") for b in saved or []}
    for block in current or []:
        a, b = scales.get(block["name"]), block.get("scale")
        if a is not None and b is not None and a != b:
            return (f"observation block {block['name']!r}: model has {a:g} m per unit, environment has {b:g} m per "
                    f"unit{SCALE_HINT}")
    return None


def check_compatible(source: str, spec: GroupSpec, layout: Layout, env: EnvBase, any_count: bool = False) -> None:
    """Refuse an environment whose group spec or observation layout differs from those ``source``
    (e.g. ``"the checkpoint <path>"``) was trained on; with ``any_count`` (count-invariant
    networks) the number of agents and of entities may differ."""
    counts = ("n_agents", "observation_dim") if any_count else ()
    differences = [d for d in spec.differences(GroupSpec.of(env, spec.group)) if not d.startswith(counts)]
    if differences:
        raise ValueError(f"{source} was trained on other specs than this environment's: "
                         + "; ".join(differences))
    current = layout_signature(env, spec.group)
    if any_count:
        layout, current = _any_entity_count(layout), _any_entity_count(current)
    difference = layout_difference(layout, current)
    if difference:
        raise ValueError(f"{source} was trained on another observation layout: {difference}")


def _any_entity_count(layout: Layout) -> Layout:
    """``layout`` with the slot counts of its entity sets (blocks with a ``present`` field) left open."""
    if layout is None:
        return None
    return [dict(b, slots="any") if "present" in b["fields"] else b for b in layout]


def env_random_state(env: Optional[EnvBase]) -> Any:
    getter = getattr(_base(env), "random_state", None) if env is not None else None
    return None if getter is None else getter()


def set_env_random_state(env: EnvBase, state: Any) -> None:
    setter = getattr(_base(env), "set_random_state", None)
    if setter is not None:
        setter(state)
