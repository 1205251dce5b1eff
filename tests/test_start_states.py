"""Start states: nothing starts in contact in any env (hypothesis and the cases of the issue),
configurations too crowded to draw are refused with a clear error, and redrawn episodes stay seeded."""

import re
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import event, given, settings, strategies as st

from meancrft_rl.envs import MissionEnv, UAVEnv, UGVEnv
from meancrft_rl.mission import MissionConfig
from meancrft_rl.world import COLLISION_KINDS, ScenarioConfig
from meancrft_rl.world.geometry import pairwise
from meancrft_rl.mission.scenario import MissionScenarioConfig, generate_mission
from meancrft_rl.world.scenario import generate, ugv_footprint

REFUSALS = re.compile("too crowded|do not fit|too small to hold|no room")
"""The errors of a configuration that cannot be drawn (the property test accepts them)."""


def start_overlaps(env) -> dict[str, np.ndarray]:
    """Per env ``[B]``, the overlaps a fresh episode must not have. With UAVs aboard a UGV's
    footprint includes its take-off pads; the UAVs it carries sit on it by design."""
    s, p = env.task.state, env.task.physics
    footprint = p.launch_pad_radius + p.uav_radius if s.n_uavs else p.ugv_radius

    def touching(a, a_valid, b, b_valid, touch):
        dist = pairwise(a, b)[1]
        return (a_valid[:, :, None] & b_valid[:, None, :] & (dist <= touch + 1e-6)).any(axis=(1, 2))

    ugvs = np.ones(s.ugv_pos.shape[:2], dtype=bool)
    others = ugvs[:, :, None] & ~np.eye(s.n_ugvs, dtype=bool)
    targets = np.concatenate([s.ground_pos, s.aerial_pos], axis=1)
    targets_valid = np.concatenate([s.ground_valid, s.aerial_valid], axis=1)
    return {
        "ugv_ugv": (others & (pairwise(s.ugv_pos, s.ugv_pos)[1] <= 2 * footprint + 1e-6)).any(axis=(1, 2)),
        "ugv_obstacle": touching(s.ugv_pos, ugvs, s.obstacle_pos, s.obstacle_valid, footprint + p.obstacle_radius),
        "ugv_terrain": touching(s.ugv_pos, ugvs, s.terrain_pos, s.terrain_valid, p.ugv_radius + p.terrain_radius),
        "vehicle_target": touching(s.ugv_pos, ugvs, targets, targets_valid, footprint + p.target_radius),
        "target_obstacle": touching(targets, targets_valid, s.obstacle_pos, s.obstacle_valid,
                                    p.target_radius + p.obstacle_radius),
    }


def assert_nothing_in_contact(env) -> None:
    """At fresh episodes (a reset) and after one step with zero actions."""
    env.reset()
    for kind, hit in start_overlaps(env).items():
        assert not hit.any(), f"{kind} overlap at the start in {hit.sum()} of {hit.size} envs"
    info = env.step(env.full_action_spec.zero())["next", "info"]
    for kind in COLLISION_KINDS:
        assert not info[f"collisions_{kind}"].any(), f"a {kind} collision in the first step"
    s = env.task.state
    for name in ("ugv_ugv", "ugv_obstacle", "ugv_terrain", "uav_uav", "uav_obstacle"):
        assert not getattr(s, f"contact_{name}").any(), f"{name} contact after the first step"


@settings(max_examples=50, deadline=None)
@given(data=st.data(), kind=st.sampled_from(["ugv", "uav", "mission"]), n_ugvs=st.integers(1, 4),
       n_targets=st.integers(1, 20), n_obstacles=st.integers(0, 6), zone_radius=st.floats(10.0, 25.0),
       seed=st.integers(0, 2**16))
def test_nothing_starts_in_contact(data, kind, n_ugvs, n_targets, n_obstacles, zone_radius, seed):
    n_uavs = data.draw(st.integers(1, min(16, 4 * n_ugvs)), label="n_uavs")  # within the UGVs' capacity
    counts = dict(n_ugvs=n_ugvs, n_targets=n_targets)
    make = {
        "ugv": lambda: UGVEnv(num_envs=16, **counts, n_obstacles=n_obstacles, n_terrain=(0, 2), zone_radius=zone_radius,
                              seed=seed),
        "uav": lambda: UAVEnv(num_envs=16, **counts, n_uavs=n_uavs, n_obstacles=n_obstacles, zone_radius=zone_radius,
                              seed=seed),
        "mission": lambda: MissionEnv(MissionConfig(MissionScenarioConfig(**counts, n_uavs=n_uavs,
                                                                          obstacles_per_cluster=(0, n_obstacles)),
                                                    zone_radius=zone_radius), num_envs=16, seed=seed),
    }[kind]
    try:
        env = make()
    except ValueError as error:  # a crowded configuration is refused, with a message that says why
        assert REFUSALS.search(str(error)), error
        event(f"{kind}: refused")
        return
    event(f"{kind}: drawn")
    assert_nothing_in_contact(env)


@pytest.mark.parametrize("make", [
    lambda: UGVEnv(num_envs=16, n_ugvs=2, n_targets=(1, 6), n_obstacles=(1, 6), n_terrain=(0, 2)),  # env=paper
    lambda: UAVEnv(num_envs=16, n_ugvs=2, n_uavs=8, n_targets=(2, 10), n_obstacles=(1, 6)),
    lambda: UAVEnv(num_envs=16, n_ugvs=4, n_uavs=16, n_targets=20, n_obstacles=6),
    lambda: MissionEnv(MissionConfig(MissionScenarioConfig(world_size=2000.0, n_ugvs=4, n_uavs=8, n_targets=12,
                                                           n_clusters=(2, 4), cluster_radius=40.0)), num_envs=16),
    lambda: MissionEnv(MissionConfig(MissionScenarioConfig(world_size=2000.0, n_ugvs=4, n_uavs=8, n_targets=12,
                                                           target_placement="uniform")), num_envs=16),
], ids=["ugv-paper", "uav-paper", "uav-maxima", "mission-paper-4x8", "mission-paper-uniform"])
def test_the_papers_settings_are_drawn_without_contact(make):
    assert_nothing_in_contact(make())


# -------------------------------------------------------------- the measured cases of the issue
@pytest.mark.parametrize("n_ugvs", [6, 8])
def test_a_full_depot_starts_no_ugvs_in_contact(n_ugvs):
    """Before: a UGV-UGV collision after one zero-action step in 7 (6 UGVs) and 22 (8 UGVs) of 64 envs."""
    env = MissionEnv(MissionConfig(MissionScenarioConfig(n_ugvs=n_ugvs, n_uavs=16)), num_envs=64)
    assert_nothing_in_contact(env)


def test_sixteen_ugvs_with_uavs_are_refused_by_the_depot():
    """Before: 62 of 64 envs collided; 16 UGVs with pads cannot fit within depot_radius=10 at all."""
    with pytest.raises(ValueError, match=r"16 UGVs with the take-off pads .* within 10 m of the world's centre.* "
                                         r"larger depot_radius"):
        MissionEnv(MissionConfig(MissionScenarioConfig(n_ugvs=16, n_uavs=16)), num_envs=4)
    assert_nothing_in_contact(MissionEnv(MissionConfig(MissionScenarioConfig(n_ugvs=16, n_uavs=16, depot_radius=16.0)),
                                         num_envs=16))


@pytest.mark.parametrize("n_uavs", [8, 16])
def test_four_ugvs_with_uavs_start_apart(n_uavs):
    """Before: UGV bodies touched in 6-7 of 64 envs at the start, their take-off pads overlapped in 23."""
    env = UAVEnv(num_envs=64, n_ugvs=4, n_uavs=n_uavs)
    for _ in range(3):
        assert_nothing_in_contact(env)


def test_ugvs_too_many_for_the_start_disc_are_refused_and_never_start_in_an_obstacle():
    """Before: a UGV started inside an obstacle (up to 1.7 m deep) in about 45 of 640 episodes."""
    with pytest.raises(ValueError, match=r"3 UGVs with the take-off pads .* within 3.6 m of the zone's centre: that "
                                         r"needs at least 4.45 m; use fewer UGVs or a larger zone_radius"):
        UAVEnv(num_envs=64, n_ugvs=3, n_uavs=2, n_obstacles=4, zone_radius=12)
    env = UAVEnv(num_envs=64, n_ugvs=3, n_uavs=2, n_obstacles=4, zone_radius=15)  # a start disc just wide enough
    for _ in range(10):
        assert_nothing_in_contact(env)


# -------------------------------------------------------------------- refusals and seeding
@pytest.mark.parametrize("make, message", [
    (lambda: UGVEnv(n_ugvs=4, n_targets=20, zone_radius=14), r"the zone is too crowded: 20 targets and 4 UGVs .* "
                                                            r"larger zone_radius \(now 14 m\)"),
    (lambda: UAVEnv(n_ugvs=2, n_uavs=4, zone_radius=12), r"2 UGVs with the take-off pads .* use fewer UGVs"),
    (lambda: UAVEnv(n_ugvs=2, n_uavs=4, target_reach=1.0), r"target_reach=1 m leaves no room for aerial targets"),
    (lambda: MissionScenarioConfig(n_ugvs=9, n_uavs=9).validate(), r"9 UGVs .* larger depot_radius"),
    # Both targets in one cluster of 1 m: they do not fit side by side, so every redraw fails too.
    (lambda: MissionEnv(MissionConfig(MissionScenarioConfig(n_targets=2, n_clusters=1, cluster_radius=1.0)),
                        num_envs=2),
     r"too crowded: after 30 redraws, 2 of 2 episodes still found no place for their aerial targets; "
     r"use fewer targets, more clusters \(n_clusters\) or a larger cluster_radius"),
], ids=["crowded-zone", "crowded-start-disc", "short-reach", "crowded-depot", "crowded-cluster"])
def test_a_configuration_that_cannot_be_drawn_is_refused(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def _states_equal(a, b) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))


def test_the_same_seed_draws_the_same_start_states():
    """Half the envs of this configuration need a redraw at the first try."""
    def make(seed):
        return UAVEnv(num_envs=32, n_ugvs=4, n_uavs=8, seed=seed)

    a, b = make(3), make(3)
    assert _states_equal(a.task.state, b.task.state)
    a.reset()
    b.reset()
    assert _states_equal(a.task.state, b.task.state)
    assert not np.array_equal(make(4).task.state.ugv_pos, a.task.state.ugv_pos)
    mission = MissionConfig(MissionScenarioConfig(n_ugvs=8, n_uavs=16))  # nearly every env needs a redraw
    first, second = (MissionEnv(mission, num_envs=16, seed=1).task.state for _ in range(2))
    assert _states_equal(first, second)


def test_redraws_leave_the_first_draw_and_the_random_stream_alone():
    from meancrft_rl.world.scenario import _draw_arena  # one round of generate, without the redraws

    scenario = ScenarioConfig(n_ugvs=4, n_uavs=8, n_ground_targets=0, n_aerial_targets=(2, 8), n_obstacles=(1, 6),
                              n_terrain=0)
    first_rng, rng = np.random.default_rng(7), np.random.default_rng(7)
    first, failed = _draw_arena(scenario, first_rng, 64, False, 7.5, None, 19.5, None)
    state = generate(scenario, rng, 64, start_radius=7.5, aerial_reach=19.5)
    placed = ~np.any(list(failed.values()), axis=0)
    assert placed.any() and not placed.all(), "some episodes need a redraw"
    assert _states_equal(state.take(placed), first.take(placed)), "episodes placed at the first try are kept"
    assert rng.random() == first_rng.random(), "what is drawn next does not depend on the redraws"


@pytest.mark.parametrize("name, value, need", [
    ("aerial_fraction", None, "a finite number"), ("aerial_fraction", "0.5", "a finite number"),
    ("aerial_fraction", True, "a finite number"), ("aerial_fraction", float("nan"), "a finite number"),
    ("world_size", None, "a positive finite number"), ("cluster_radius", "30", "a positive finite number"),
    ("depot_radius", False, "a positive finite number"), ("n_ugvs", (1, 2), "an integer"), ("n_uavs", None, "an integer"),
])
def test_mission_scenario_fields_are_checked_before_use(name, value, need):
    """Before: ``aerial_fraction=None`` raised an unrelated TypeError from a comparison."""
    with pytest.raises(ValueError, match=rf"^{name} must be {need}, got {re.escape(repr(value))}$"):
        MissionScenarioConfig(**{name: value}).validate()


# -------------------------------------------------------------- mission targets placed uniformly (the paper's)
def _targets(state):
    pos = np.concatenate([state.ground_pos, state.aerial_pos], axis=1)
    return pos, np.concatenate([state.ground_valid, state.aerial_valid], axis=1)


def _mean_pairwise_distance(state) -> float:
    pos, valid = _targets(state)
    pair = valid[:, :, None] & valid[:, None, :] & ~np.eye(pos.shape[1], dtype=bool)
    return float(pairwise(pos, pos)[1][pair].mean())


def test_uniform_targets_spread_over_the_world_inside_the_walls_and_off_the_depot():
    config = MissionScenarioConfig(n_targets=20, target_placement="uniform").validate()  # a 300 m world
    state = generate_mission(config, np.random.default_rng(0), 32)
    pos, valid = _targets(state)
    assert valid.all(), "every target placed"
    clustered = generate_mission(MissionScenarioConfig(n_targets=20, n_clusters=1).validate(), np.random.default_rng(0), 32)
    # One cluster of radius 30: mean pairwise distance about 0.9 * 30 m; uniform over a square of
    # side 2 * reach it is about 0.52 * 2 * reach (226 m here).
    reach = config.half_size - config.cluster_margin
    assert _mean_pairwise_distance(state) > 0.9 * 0.5214 * 2 * reach > 3 * _mean_pairwise_distance(clustered)
    # Each quadrant holds about a quarter of the 640 targets.
    share = [np.mean((np.sign(pos[..., 0]) == sx) & (np.sign(pos[..., 1]) == sy)) for sx in (-1, 1) for sy in (-1, 1)]
    np.testing.assert_allclose(share, 0.25, atol=0.05)
    # Inside the world with the clusters' wall margin; clear of the UGVs at the depot.
    assert np.abs(pos).max() <= reach + config.cluster_radius
    p = config.physics
    gap = pairwise(state.ugv_pos, pos)[1]
    assert gap.min() >= ugv_footprint(p, config.n_uavs) + p.target_radius


def test_uniform_placement_puts_each_targets_obstacles_and_terrain_around_it():
    config = MissionScenarioConfig(n_targets=(3, 8), cluster_radius=10.0, obstacles_per_cluster=2, terrain_per_cluster=1,
                                   target_placement="uniform").validate()
    state = generate_mission(config, np.random.default_rng(1), 32)
    pos, valid = _targets(state)
    p = config.physics
    n_targets = valid.sum(axis=1)
    assert n_targets.min() == 3 and n_targets.max() == 8
    for kind, per_target, radius in (("obstacle", 2, p.obstacle_radius), ("terrain", 1, p.terrain_radius)):
        disc, disc_valid = getattr(state, f"{kind}_pos"), getattr(state, f"{kind}_valid")
        count = disc_valid.sum(axis=1)
        assert (count <= per_target * n_targets).all() and count.sum() >= 0.9 * per_target * n_targets.sum()
        # Slot j belongs to cluster j // per_target, whose target is the (j // per_target)-th target
        # (ground ones first): within cluster_radius + radius of the cluster's centre, as its target
        # lies within cluster_radius of it.
        for b in range(state.batch_size):
            own = pos[b][valid[b]][np.flatnonzero(disc_valid[b]) // per_target]
            assert (np.linalg.norm(disc[b][disc_valid[b]] - own, axis=1) <= 2 * config.cluster_radius + radius + 1e-9).all()


def test_uniform_placement_is_seeded_and_ignores_n_clusters():
    config = MissionScenarioConfig(n_targets=(4, 12), target_placement="uniform")
    first, second = (generate_mission(config, np.random.default_rng(5), 8) for _ in range(2))
    assert _states_equal(first, second)
    assert not np.array_equal(generate_mission(config, np.random.default_rng(6), 8).aerial_pos, first.aerial_pos)
    other = MissionScenarioConfig(n_targets=(4, 12), n_clusters=1, target_placement="uniform")
    assert _states_equal(generate_mission(other, np.random.default_rng(5), 8), first)
    env = MissionEnv(MissionConfig(config), num_envs=4, seed=2)
    assert _states_equal(env.task.state, MissionEnv(MissionConfig(config), num_envs=4, seed=2).task.state)


@pytest.mark.parametrize("value", ["scattered", "", None, 1])
def test_target_placement_must_be_clustered_or_uniform(value):
    with pytest.raises(ValueError, match=rf"^target_placement must be one of \['clustered', 'uniform'\], got {re.escape(repr(value))}$"):
        MissionScenarioConfig(target_placement=value).validate()


@pytest.mark.parametrize("make", [
    lambda: UGVEnv(num_envs=200, n_ugvs=4, n_targets=(1, 6), n_obstacles=(1, 3), n_terrain=(0, 2), zone_radius=10.0,
                   arena_radius=20.0, seed=3),
    lambda: UAVEnv(num_envs=200, n_ugvs=1, n_uavs=2, n_targets=(2, 4), n_obstacles=(1, 3), zone_radius=10.0,
                   arena_radius=20.0, seed=3),
    lambda: UAVEnv(num_envs=200, n_ugvs=2, n_uavs=8, n_obstacles=(1, 3), zone_radius=10.0, arena_radius=20.0, seed=3),
    lambda: UAVEnv(num_envs=200, n_ugvs=4, n_uavs=16, n_obstacles=(1, 3), zone_radius=10.0, arena_radius=20.0, seed=3),
])
def test_an_arena_beyond_the_zone_keeps_the_targets_in_the_zone(make):
    env = make()
    s, p = env.task.state, env.task.physics
    assert env.task.world.half_size == 20.0  # the walls bound the arena
    targets = np.concatenate([s.ground_pos[s.ground_valid], s.aerial_pos[s.aerial_valid]])
    assert np.linalg.norm(targets, axis=-1).max() <= 10.0 - p.target_radius + 1e-9
    assert np.linalg.norm(s.obstacle_pos[s.obstacle_valid], axis=-1).max() <= 20.0 - p.obstacle_radius
    assert np.linalg.norm(s.obstacle_pos[s.obstacle_valid], axis=-1).max() > 10.0  # obstacles use the room
    assert np.linalg.norm(s.ugv_pos, axis=-1).max() <= 20.0
    assert_nothing_in_contact(env)


def test_uav_training_starts_the_ugvs_near_the_centre_or_in_an_arena_beyond_the_zone():
    """Without demos: within 0.3 zone_radius, or anywhere in the arena (a 10 m zone cannot hold
    four UGVs with their take-off pads), as UGVTask's starts, which the demos replay."""
    near = UAVEnv(num_envs=400, n_ugvs=2, n_uavs=4, zone_radius=25.0, seed=0)
    assert near.task.start_radius == 7.5
    assert np.linalg.norm(near.task.state.ugv_pos, axis=-1).max() <= 7.5
    wide = UAVEnv(num_envs=400, n_ugvs=4, n_uavs=16, n_obstacles=(1, 3), zone_radius=10.0, arena_radius=20.0, seed=0)
    assert wide.task.start_radius is None
    outside = np.linalg.norm(wide.task.state.ugv_pos, axis=-1) > 10.0
    assert 0.5 < outside.mean() < 0.9  # a 20 m disc beyond a 10 m zone: about 3/4 of its area


def test_a_zone_too_crowded_for_its_ugvs_names_the_arena_as_a_fix():
    with pytest.raises(ValueError, match=r"too crowded: 4 targets and 4 UGVs .* or an arena_radius beyond the zone"):
        UAVEnv(num_envs=2, n_ugvs=4, n_uavs=16, n_obstacles=(1, 3), zone_radius=10.0, arena_radius=12.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(zone_radius=10.0), r"arena_radius >= 12.0"),
    (dict(zone_radius=10.0, arena_radius=9.0), r"arena_radius must be a finite number >= 10.0"),
])
def test_an_arena_that_cannot_hold_the_obstacles_is_refused_with_the_fix(kwargs, message):
    with pytest.raises(ValueError, match=message):
        UGVEnv(num_envs=2, **kwargs)


def test_a_20_m_arena_places_about_every_obstacle_a_12_m_one_fewer_than_half():
    """The numbers of docs/environments.md: 4 UGVs, 1-6 targets, 1-3 obstacles (2 on average asked
    for) and 0-2 terrain patches around a 10 m zone, 400 episodes, seed 0."""
    placed = {}
    for arena in (12.0, 20.0):
        env = UGVEnv(num_envs=400, n_ugvs=4, n_targets=(1, 6), n_obstacles=(1, 3), n_terrain=(0, 2), zone_radius=10.0,
                     arena_radius=arena, seed=0)
        placed[arena] = env.task.state.obstacle_valid.sum(axis=1).mean()
    assert placed[12.0] == pytest.approx(0.41) and placed[20.0] == pytest.approx(1.965)


def _target_gaps(task, points: np.ndarray) -> np.ndarray:
    """``[B, T]`` edge-to-edge gap from each aerial target to its UAV's UGV's point (UAV j rides
    UGV j mod n_ugvs, target j is UAV j mod n_uavs's), masked-out targets 0."""
    s, p = task.state, task.physics
    carrier = np.arange(s.aerial_pos.shape[1]) % s.n_uavs % s.n_ugvs
    gap = np.linalg.norm(s.aerial_pos - points[:, carrier], axis=-1) - (p.uav_radius + p.target_radius)
    return np.where(s.aerial_valid, gap, 0.0)


def _straight_demos(episodes: int, steps: int, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``[episodes, steps, 1, 2]`` UGV demos driving from ``start`` to ``end``."""
    t = np.linspace(0.0, 1.0, steps)[None, :, None, None]
    return start[:, None, None] * (1 - t) + end[:, None, None] * t


@pytest.mark.parametrize("demos", [False, True], ids=["scripted-route", "demo-route"])
def test_with_more_targets_than_uavs_every_target_is_in_reach_of_where_the_ugv_waits(demos):
    """The world assigns targets in its own order, so one UAV flying twice may get any target once
    its UGV has moved on: each lies within a round trip of the end of the UGV's route."""
    rng = np.random.default_rng(0)
    kwargs = dict(num_envs=300, n_ugvs=1, n_uavs=2, n_targets=4, n_obstacles=(1, 6), zone_radius=25.0, seed=5)
    if demos:
        start, end = rng.uniform(-15, 15, (50, 2)), rng.uniform(-15, 15, (50, 2))
        kwargs["ugv_demos"] = _straight_demos(50, 40, start, end)
    env = UAVEnv(**kwargs)
    for _ in range(2):  # fresh episodes and episodes drawn again at a reset
        task = env.task
        reach = task.world.launch_reach
        assert _target_gaps(task, task.routes[:, -1]).max() <= reach + 1e-9
        # The route goes somewhere: some targets are beyond a round trip from the start.
        assert (_target_gaps(task, task.routes[:, 0]) > reach).any()
        env.reset()


def _route_clearance(task) -> np.ndarray:
    """``[B]`` smallest gap, edge to edge, between a UGV on any point of its route and a valid
    obstacle (``inf`` without one)."""
    s, p = task.state, task.physics
    points = task.routes.reshape(task.num_envs, -1, 2)
    dist = np.linalg.norm(points[:, :, None] - s.obstacle_pos[:, None], axis=-1) - (p.ugv_radius + p.obstacle_radius)
    return np.where(s.obstacle_valid[:, None], dist, np.inf).min(axis=(1, 2))


@pytest.mark.parametrize("demos", [False, True], ids=["scripted-route", "demo-route"])
def test_obstacles_keep_clear_of_the_ugvs_routes(demos):
    """A UGV driven along its route into an obstacle would be pinned against it (its UAVs then
    land beside the obstacle or not at all): obstacles keep ROUTE_GAP off every route, straight
    (scripted) or recorded, and the UGVs drive their routes without touching one."""
    from meancrft_rl.world.scenario import ROUTE_GAP

    rng = np.random.default_rng(1)
    kwargs = dict(num_envs=200, n_ugvs=2, n_uavs=4, n_targets=4, n_obstacles=(1, 6), zone_radius=25.0, seed=3,
                  max_steps=60)
    if demos:
        start, end = rng.uniform(-12, 12, (40, 2, 2)), rng.uniform(-12, 12, (40, 2, 2))
        t = np.linspace(0.0, 1.0, 40)[None, :, None, None]
        kwargs["ugv_demos"] = start[:, None] * (1 - t) + end[:, None] * t
    env = UAVEnv(**kwargs)
    task = env.task
    # Straight routes are checked between their points too: 0.5 m apart, a chord of a 4.5 m disc
    # passes at most 0.007 m nearer than its ends.
    assert _route_clearance(task).min() >= ROUTE_GAP - 0.01
    assert task.state.obstacle_valid.sum(axis=1).mean() > 2.5  # most of the 1-6 asked for (3.5 on average) still fit
    for _ in range(kwargs["max_steps"]):
        task.step({"uav": np.zeros((task.num_envs, 4, 2))})
    assert task.state.collisions[:, COLLISION_KINDS.index("ugv_obstacle")].sum() == 0
