import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from meancrft_rl.world import PhysicsConfig, World, WorldState  # noqa: E402


@pytest.fixture
def physics() -> PhysicsConfig:
    return PhysicsConfig()


def world_from(state: WorldState, physics: PhysicsConfig | None = None, half_size: float = 50.0) -> World:
    """A one-scene world that always resets to ``state`` (for hand-built test scenes)."""
    return World(physics or PhysicsConfig(), half_size, lambda rng, n: _repeat(state, n), batch_size=state.batch_size)


def _repeat(state: WorldState, n: int) -> WorldState:
    copy = state.copy()
    if copy.batch_size != n:
        raise AssertionError("hand-built scenes reset whole")
    return copy


def scene(n_ugvs=1, n_uavs=0, ground=(), aerial=(), obstacles=(), terrain=(), ugv_pos=None, battery=50.0) -> WorldState:
    """One env with entities at the given positions (all valid)."""
    s = WorldState.empty(1, n_ugvs, n_uavs, len(ground), len(aerial), len(obstacles), len(terrain), battery=battery)
    for name, points in (("ground", ground), ("aerial", aerial), ("obstacle", obstacles), ("terrain", terrain)):
        if len(points):
            getattr(s, f"{name}_pos")[0] = np.asarray(points, float)
            getattr(s, f"{name}_valid")[0] = True
    if ugv_pos is not None:
        s.ugv_pos[0] = np.asarray(ugv_pos, float)
        s.uav_pos[0] = s.ugv_pos[0][s.uav_carrier[0]]
    return s


def offline_wandb_record(out) -> bytes:
    """The bytes of the one offline wandb run under ``out``, once the wandb service has written them.

    The service process writes the record asynchronously; ``wandb.teardown`` waits for it to exit."""
    import wandb

    wandb.teardown()
    records = list((out / "wandb").glob("offline-run-*/run-*.wandb"))
    assert len(records) == 1
    return records[0].read_bytes()


def assert_same(a, b, path="state"):
    """Recursive exact equality of state dicts (tensors, dicts, lists, scalars)."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.shape == b.shape and torch.equal(a, b), path
    elif isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys {set(a) ^ set(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"
