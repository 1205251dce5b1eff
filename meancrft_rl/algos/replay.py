"""A replay buffer for off-policy learners that stores each observation once.

A plain ``TensorDictReplayBuffer`` keeps a transition's observation and its next observation,
so every observation is stored twice (the next observation of step t is the observation of
step t + 1). :class:`CompactReplayBuffer` writes observations to a ring of *cells* and keeps,
per transition, the action, next reward, done, terminated and the serial numbers of the two
cells holding its observation and next observation (int64, 16 bytes).

Layout. Cells are written per env in time order: ``o_t`` (only where it is not the cell already
written as ``o'_{t-1}``), then ``o'_t``. ``o'_t`` and ``o_{t+1}`` share a cell only when their bits
are equal; at an episode end (or any reset) the terminal ``o'_t`` the env returned keeps its own
cell before the reset ``o_{t+1}``, so bootstrapping through truncation sees the true terminal
observation. Linking by bits rather than by ``done`` makes every stored transition bit-for-bit
the plain buffer's whatever reset logic the env has, and makes a new collector (whose envs start
afresh) need no call: its first observation is linked to the last batch's only if it is equal.
The last ``o'`` of each batch is written at once, so every transition is sampleable as soon as
it arrives. Transitions sit in the slots a plain buffer of the same capacity would use (the
batch flattened env-major, the oldest overwritten when full).

Cells beyond ``capacity`` (``spare_cells``) hold the terminal observations, each env's latest
observation, and up to about one batch of cells of already overwritten transitions (a batch's
first step reuses a cell of the previous batch). When they run short, the oldest cells are
overwritten before their transitions; those transitions are then never sampled and ``len()`` is
below ``capacity``; what is sampled stays exact. The default, ``capacity // 16``, suits episodes
of 16+ steps when ``frames_per_batch + num_envs`` is small next to it; short-episode runs or
small buffers should pass about ``episode ends among capacity transitions + frames_per_batch +
num_envs``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage
from torchrl.data.replay_buffers.storages import TensorStorage

from ..io import PathType, atomic_path
from .checkpoint import read_torch_file

__all__ = ["CompactReplayBuffer", "read_buffer_file", "write_buffer_file"]

BUFFER_FORMAT_VERSION = 3
"""3: a list of buffers, one per agent layout; 2, one buffer (still read)."""

_INT_OF_SIZE = {1: torch.uint8, 2: torch.int16, 4: torch.int32, 8: torch.int64}


def _same_bits(a: torch.Tensor, b: torch.Tensor, lead: int) -> torch.Tensor:
    """Whether a and b are bitwise equal over their dims after the first ``lead`` (so that
    ``-0.0`` and ``0.0`` do not share a cell, while identical NaNs do)."""
    ints = _INT_OF_SIZE[a.element_size()]
    return (a.view(ints) == b.view(ints)).reshape(*a.shape[:lead], -1).all(-1)


def _layout(entries: dict) -> dict:
    """Each stored entry's (shape of one row, dtype)."""
    return {key: (tuple(value.shape[1:]), value.dtype) for key, value in entries.items()}


class CompactReplayBuffer:
    """Transitions of one agent group collected by a TorchRL collector; see the module docstring.

    ``capacity`` counts transitions (all agents of one env frame). Observations are kept in
    ``observation_dtype`` (e.g. ``torch.float16`` halves them) and sampled as float32.
    ``storage`` builds each backing storage from its size (default ``LazyTensorStorage`` on
    ``device``; e.g. ``LazyMemmapStorage`` for files). Sampling draws from torch's global RNG."""

    _CONFIG = ("capacity", "num_cells", "num_envs", "group")  # what a loaded state must match

    def __init__(self, capacity: int, batch_size: int, group: str, *, num_envs: int,
                 observation_dtype: torch.dtype = torch.float32, device="cpu", spare_cells: Optional[int] = None,
                 storage: Optional[Callable[[int], TensorStorage]] = None):
        if capacity < 1 or batch_size < 1 or num_envs < 1 or (spare_cells is not None and spare_cells < 0):
            raise ValueError("capacity, batch_size and num_envs must be positive and spare_cells not negative")
        self.capacity, self.batch_size, self.group, self.num_envs = capacity, batch_size, group, num_envs
        self.observation_dtype, self.device = observation_dtype, torch.device(device)
        self.spare_cells = capacity // 16 if spare_cells is None else spare_cells
        self.num_cells = capacity + self.spare_cells
        self._make_storage = storage or (lambda size: LazyTensorStorage(size, device=self.device))
        g = group
        self._row_keys = {"action": (g, "action"), "reward": ("next", g, "reward"), "done": ("next", g, "done"),
                          "terminated": ("next", g, "terminated")}  # stored per transition, flat
        self.keys = [(g, "observation"), ("next", g, "observation"), *self._row_keys.values()]
        self.empty()

    @staticmethod
    def bytes_for(capacity: int, n_agents: int, obs_dim: int, action_dim: int, *, num_envs: int = 1,
                  observation_dtype: torch.dtype = torch.float32, spare_cells: Optional[int] = None) -> int:
        """Bytes a full buffer allocates for float32 observations/actions/rewards and bool dones."""
        cell = n_agents * obs_dim * torch.empty((), dtype=observation_dtype).element_size()
        transition = 4 * n_agents * (action_dim + 1) + 2 * n_agents + 16
        spare = capacity // 16 if spare_cells is None else spare_cells
        return capacity * transition + (capacity + spare) * cell + num_envs * (n_agents * obs_dim * 4 + 8)

    def empty(self) -> None:
        """Drop every transition and release the storages."""
        self._transitions = self._make_storage(self.capacity)  # slots as in a plain buffer
        self._cells = self._make_storage(self.num_cells)  # cell of serial s at s % num_cells
        self._cursor = self._size = self._written = 0  # next slot, filled slots, cells ever written
        self._carry_obs: Optional[torch.Tensor] = None  # per env, the newest o' (input dtype) ...
        self._carry_serial = torch.zeros(self.num_envs, dtype=torch.int64, device=self.device)  # ... and its cell
        self._valid: Optional[torch.Tensor] = None  # sampleable slots when some lost their cells; None: all

    def __len__(self) -> int:
        return self._size if self._valid is None else len(self._valid)

    def nbytes(self) -> int:
        """Bytes allocated now (storages are allocated by the first extend)."""
        stores = sum(s._storage.bytes() for s in (self._transitions, self._cells) if s.initialized)
        carry = 0 if self._carry_obs is None else self._carry_obs.nbytes + self._carry_serial.nbytes
        return stores + carry

    def extend(self, batch: TensorDictBase) -> None:
        """Add a collector batch, ``[num_envs, T]`` (or ``[T]`` for one env), holding ``self.keys``.
        Consecutive calls take consecutive batches of each env (a new collector may start anew)."""
        missing = [k for k in self.keys if k not in batch.keys(True)]
        if missing:
            raise ValueError(f"the batch lacks {missing}; a CompactReplayBuffer needs {self.keys}")
        data = batch.select(*self.keys)
        data = data.unsqueeze(0) if data.ndim == 1 else data.reshape(-1, data.shape[-1])
        E, T = data.shape
        if E != self.num_envs:
            raise ValueError(f"the batch has {E} envs, this buffer was made for num_envs={self.num_envs}")
        g = self.group
        obs, nxt = data.get((g, "observation")), data.get(("next", g, "observation"))
        # o_t needs a cell of its own unless it is the cell written as o'_{t-1}
        first = (torch.zeros(E, dtype=torch.bool, device=obs.device) if self._carry_obs is None
                 else _same_bits(self._carry_obs, obs[:, 0], 1))
        new_start = ~torch.cat([first[:, None], _same_bits(nxt[:, :-1], obs[:, 1:], 2)], 1)
        emit = torch.stack([new_start, torch.ones_like(new_start)], -1)  # [E, T, (o_t, o'_t)], env-major
        serial = self._written + emit.reshape(-1).cumsum(0).reshape(E, T, 2) - 1
        next_serial = serial[..., 1]
        prev_next = torch.cat([self._carry_serial.to(obs.device)[:, None], next_serial[:, :-1]], 1)
        obs_serial = torch.where(new_start, serial[..., 0], prev_next)

        cells = torch.stack([obs, nxt], 2)[emit].to(self.observation_dtype)  # [M, n, d] in write order
        self._write(self._cells, self._written, TensorDict(observation=cells, batch_size=cells.shape[:1]))
        self._written += len(cells)
        rows = TensorDict({name: data.get(key).flatten(0, 1) for name, key in self._row_keys.items()},
                          batch_size=[E * T], device=self.device)
        rows.set("cells", torch.stack([obs_serial, next_serial], -1).reshape(-1, 2))
        self._write(self._transitions, self._cursor, rows)
        self._cursor = (self._cursor + len(rows)) % self.capacity
        self._size = min(self._size + len(rows), self.capacity)
        self._carry_obs, self._carry_serial = nxt[:, -1].clone(), next_serial[:, -1].to(self.device)
        self._update_valid()

    @staticmethod
    def _write(store: TensorStorage, start: int, rows: TensorDictBase) -> None:
        """Write rows to consecutive slots of a ring from ``start``; only the last ``max_size`` fit."""
        skip = max(0, len(rows) - store.max_size)
        store.set((start + skip + torch.arange(len(rows) - skip)) % store.max_size, rows[skip:])

    def _update_valid(self) -> None:
        """Transitions whose observation cell was overwritten are not sampleable (their next cell,
        written later, is then still there)."""
        oldest = self._written - self.num_cells
        if oldest <= 0:
            self._valid = None
            return
        alive = self._transitions.get(slice(0, self._size)).get("cells")[:, 0] >= oldest
        self._valid = None if bool(alive.all()) else alive.nonzero().squeeze(1)

    def sample(self, batch_size: Optional[int] = None) -> TensorDict:
        """``[batch_size]`` transitions drawn uniformly (with replacement) from the sampleable ones."""
        n = len(self)
        if n == 0:
            raise RuntimeError("cannot sample from an empty CompactReplayBuffer")
        pick = torch.randint(n, (batch_size or self.batch_size,))
        return self._gather(pick if self._valid is None else self._valid[pick])

    def transitions(self) -> TensorDict:
        """Every sampleable transition, in slot order (the order of a plain buffer's storage)."""
        return self._gather(torch.arange(self._size) if self._valid is None else self._valid)

    def _gather(self, slots: torch.Tensor) -> TensorDict:
        rows = self._transitions.get(slots.to(self.device))
        cells = rows.get("cells") % self.num_cells
        obs, nxt = (self._cells.get(cells[:, i]).get("observation").to(torch.float32) for i in (0, 1))
        agents = [len(slots), rows.get("action").shape[1]]  # group entries are [batch, n_agents, ...]
        g = self.group
        return TensorDict({g: TensorDict(observation=obs, action=rows.get("action"), batch_size=agents),
                           "next": TensorDict({g: TensorDict(observation=nxt, reward=rows.get("reward"),
                                                             done=rows.get("done"), terminated=rows.get("terminated"),
                                                             batch_size=agents)}, batch_size=agents[:1])},
                          batch_size=agents[:1], device=self.device)

    def state_dict(self) -> dict:
        """Plain tensors, ints and strings (loads with ``torch.load(weights_only=True)``)."""
        filled = min(self._written, self.num_cells)
        return {**{name: getattr(self, name) for name in self._CONFIG},
                "observation_dtype": str(self.observation_dtype).removeprefix("torch."),
                "cursor": self._cursor, "size": self._size, "written": self._written,
                "transitions": self._transitions.get(slice(0, self._size)).clone().to_dict() if self._size else {},
                "cells": self._cells.get(slice(0, filled)).get("observation").clone() if filled else None,
                "carry_obs": self._carry_obs, "carry_serial": self._carry_serial}

    def load_state_dict(self, state: dict) -> None:
        """Replace the content with a :meth:`state_dict` of a buffer of the same configuration."""
        mine = {**{name: getattr(self, name) for name in self._CONFIG},
                "observation_dtype": str(self.observation_dtype).removeprefix("torch.")}
        theirs = {name: state.get(name) for name in mine}
        if theirs != mine:
            raise ValueError(f"the replay buffer state was made with {theirs}, this buffer has {mine}")
        theirs = _layout({**state["transitions"], "observation": state["cells"]}) if state["size"] else {}
        mine = _layout({**self._transitions.get(slice(0, 1)).to_dict(),
                        "observation": self._cells.get(slice(0, 1)).get("observation")}) if self._size else {}
        if theirs and mine and theirs != mine:
            raise ValueError(f"the replay buffer state holds entries of (shape, dtype) {theirs}, this buffer {mine}")
        self.empty()
        if state["size"]:
            rows = TensorDict(state["transitions"], batch_size=[state["size"]], device=self.device)
            self._write(self._transitions, 0, rows)
        if state["cells"] is not None:
            cells = state["cells"]
            self._write(self._cells, 0, TensorDict(observation=cells, batch_size=cells.shape[:1], device=self.device))
        self._cursor, self._size, self._written = state["cursor"], state["size"], state["written"]
        carry = state["carry_obs"]
        self._carry_obs = None if carry is None else carry.to(self.device)
        self._carry_serial = state["carry_serial"].to(self.device)
        self._update_valid()


def write_buffer_file(path: PathType, group: str, num_timesteps: int, buffers: list[dict]) -> Path:
    """Write ``buffers`` (``{"spec": GroupSpec fields, "state": CompactReplayBuffer.state_dict()}``
    each) to one file, atomically; ``torch.load(weights_only=True)`` reads it."""
    payload = {"format_version": BUFFER_FORMAT_VERSION, "group": group, "num_timesteps": num_timesteps,
               "buffers": buffers}
    path = Path(path)
    with atomic_path(path, suffix=path.suffix) as tmp:
        torch.save(payload, tmp)
    return path


def read_buffer_file(path: PathType, device="cpu") -> list[dict]:
    """The buffers of a file written by :func:`write_buffer_file` (or of format 2, one buffer)."""
    payload = read_torch_file(path, "replay buffer", device)
    version = payload.get("format_version") if isinstance(payload, dict) else None
    if version not in (2, BUFFER_FORMAT_VERSION):
        raise ValueError(f"{path} is not a MADDPG replay buffer file of format_version {BUFFER_FORMAT_VERSION}")
    return payload["buffers"] if version == BUFFER_FORMAT_VERSION else [payload]
