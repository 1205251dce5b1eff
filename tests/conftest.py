import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from meancrft_rl.mission.scenario import MissionScenarioConfig  # noqa: E402
from meancrft_rl.world import PhysicsConfig, World, WorldState  # noqa: E402


BEFORE_TAKEOVER = "meancrft+zoning+zone_order+split+carry_to_reach"
"""``meancrft_plus`` without the stall takeover: the zone-to-zone behaviour most mission tests pin."""

# One tight cluster (radius 8 m, so every target lies within 16 m of every other): a zone of
# radius 25 m around any target covers them all, so the cover zoning gives exactly one zone.
ONE_ZONE = MissionScenarioConfig(world_size=120.0, n_ugvs=2, n_uavs=4, n_targets=4, n_clusters=1, cluster_radius=8.0,
                                 obstacles_per_cluster=(0, 1), terrain_per_cluster=0)
# Three clusters, zones of radius 12 m: two or three zones per episode (checked per test).
SEVERAL_ZONES = MissionScenarioConfig(world_size=160.0, n_ugvs=2, n_uavs=4, n_targets=6, n_clusters=3,
                                      cluster_radius=8.0, obstacles_per_cluster=(0, 1), terrain_per_cluster=0)


def several_zone_task(k, seed=0):
    """One SEVERAL_ZONES mission with zones of 12 m and K = ``k``, on a map of three zones."""
    from meancrft_rl.mission import MissionConfig, MissionTask

    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=k), BEFORE_TAKEOVER,
                       num_envs=1, seed=seed)
    assert task.orchestrator.zone_count[0] == 3
    return task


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
