"""Rendering: PNG and GIF files, artist counts per entity kind, colours, trails, zones, atomic writes."""

import inspect
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from PIL import Image  # noqa: E402

from meancrft_rl import viz  # noqa: E402
from meancrft_rl.envs import UAVEnv  # noqa: E402
from meancrft_rl.viz import scene  # noqa: E402
from meancrft_rl.viz import (  # noqa: E402
    EpisodeRecorder, FrameRenderer, ZoneCircles, render_state, rgb_array, save_gif, save_png, select_env,
    trails_from_frames,
)
from meancrft_rl.world import CARRIED, FLYING, LOST, PhysicsConfig, WorldState  # noqa: E402

PHYSICS = PhysicsConfig()


def full_scene() -> WorldState:
    """Every kind of entity: 2 UGVs; UAVs carried, flying and lost; reached and unreached targets of both kinds."""
    s = WorldState.empty(1, 2, 3, n_ground=2, n_aerial=2, n_obstacles=2, n_terrain=1)
    s.ugv_pos[0] = [[-10.0, -10.0], [8.0, -12.0]]
    s.ground_pos[0], s.ground_valid[0], s.ground_reached[0] = [[-15.0, 10.0], [15.0, 15.0]], True, [True, False]
    s.aerial_pos[0], s.aerial_valid[0], s.aerial_reached[0] = [[0.0, 18.0], [-18.0, -2.0]], True, [False, True]
    s.obstacle_pos[0], s.obstacle_valid[0] = [[0.0, 0.0], [12.0, 2.0]], True
    s.terrain_pos[0], s.terrain_valid[0] = [[-6.0, 12.0]], True
    s.uav_status[0] = [CARRIED, FLYING, LOST]
    s.uav_carrier[0] = [0, -1, -1]
    s.uav_pos[0] = [s.ugv_pos[0, 0], [5.0, 10.0], [-12.0, 4.0]]
    s.steps[0] = 17
    return s


def by_gid(fig, gid):
    ax = fig.axes[0]
    return [a for a in (*ax.patches, *ax.lines) if a.get_gid() == gid]


def contains_colour(rgb, colour, tol=3):
    target = np.round(np.array(to_rgb(colour)) * 255)
    return bool((np.abs(rgb.astype(int) - target).max(axis=-1) <= tol).any())


def test_all_entity_kinds_are_drawn():
    zones = ZoneCircles(np.array([[0.0, 0.0], [10.0, 10.0]]), 12.0)
    fig = render_state(full_scene(), PHYSICS, half_size=25, zones=zones)
    counts = {gid: len(by_gid(fig, gid)) for gid in (
        "zone", "obstacle", "terrain", "ground_target", "aerial_target", "ugv", "uav_flying", "uav_carried", "uav_lost")}
    assert counts == dict(zone=2, obstacle=2, terrain=1, ground_target=2, aerial_target=2, ugv=2, uav_flying=1,
                          uav_carried=1, uav_lost=1)
    assert len(by_gid(fig, "ground_target_reached")) == len(by_gid(fig, "ground_target_unreached")) == 1
    circles = [p for p in fig.axes[0].patches if isinstance(p, Circle)]
    # zones (outline + fill) + obstacles + terrain + targets + UGVs
    assert len(circles) == 2 * 2 + 2 + 1 + 4 + 2
    # True radii in metres.
    assert {round(p.get_radius(), 6) for p in by_gid(fig, "obstacle")} == {PHYSICS.obstacle_radius}
    assert {round(p.get_radius(), 6) for p in by_gid(fig, "ugv")} == {PHYSICS.ugv_radius}
    assert {p.get_facecolor()[3] > 0 for p in by_gid(fig, "ground_target")} == {True, False}  # filled and hollow
    assert "step 17" in fig.axes[0].get_title() and "UAVs lost 0" in fig.axes[0].get_title()
    assert fig.axes[0].get_aspect() == 1.0
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"obstacle", "rough terrain", "UAV lost", "UAV carried", "aerial target, reached", "zone"} <= set(labels)


def test_colours_show_in_pixels():
    rgb = rgb_array(full_scene(), PHYSICS, half_size=25)
    assert rgb.dtype == np.uint8 and rgb.ndim == 3 and rgb.shape[2] == 3
    for colour in (scene.OBSTACLE_FACE, scene.UGV_COLOURS[0], scene.UGV_COLOURS[1], scene.UAV_COLOURS[1]):
        assert contains_colour(rgb, colour), colour
    # No UAV 2 triangle: it is lost; its x is drawn in its colour.
    assert contains_colour(rgb, scene.UAV_COLOURS[2], tol=20)


def test_invalid_slots_are_not_drawn_and_env_index_selects():
    s = WorldState.empty(3, 1, 0, n_ground=3, n_obstacles=4)
    s.obstacle_pos[1, :2], s.obstacle_valid[1, :2] = [[5.0, 5.0], [-5.0, 5.0]], True
    s.ground_pos[2, 0], s.ground_valid[2, 0] = [3.0, -3.0], True
    fig = render_state(s, PHYSICS, env_index=1, half_size=20)
    assert len(by_gid(fig, "obstacle")) == 2 and len(by_gid(fig, "ground_target")) == 0
    fig = render_state(s, PHYSICS, env_index=-1, half_size=20)
    assert len(by_gid(fig, "obstacle")) == 0 and len(by_gid(fig, "ground_target")) == 1
    with pytest.raises(IndexError):
        render_state(s, PHYSICS, env_index=3)
    one = select_env(s, 2)
    assert one.batch_size == 1 and one.ground_valid[0, 0]


def test_zones_in_every_accepted_form():
    centers = np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0]])
    forms = [
        dict(zones=ZoneCircles(centers, 10.0)),
        dict(zones=SimpleNamespace(centers=centers, radius=np.array([8.0, 9.0, 10.0]))),
        dict(zones=(centers, 10.0)),
        dict(zones=centers, zone_radius=10.0),
    ]
    for kw in forms:
        fig = render_state(full_scene(), PHYSICS, half_size=30, **kw)
        assert len(by_gid(fig, "zone")) == 3, kw
    with pytest.raises(ValueError, match="zone_radius"):
        render_state(full_scene(), PHYSICS, zones=centers)
    with pytest.raises(ValueError, match="positive"):
        render_state(full_scene(), PHYSICS, zones=(centers, -1.0))


def test_zones_from_assign_zones():
    zoning = pytest.importorskip("meancrft_rl.zoning")
    points = np.random.default_rng(0).uniform(-40, 40, (30, 2))
    try:
        result = zoning.assign_zones(points, 15.0)
    except Exception as error:  # another module, still moving: only its output's shape matters here
        pytest.skip(f"assign_zones unavailable: {error}")
    fig = render_state(full_scene(), PHYSICS, half_size=60, zones=result)
    assert len(by_gid(fig, "zone")) == len(np.asarray(result.centers))


def test_half_size_is_inferred():
    fig = render_state(full_scene(), PHYSICS)  # farthest entity: aerial target at 18 m + 2 m radius
    lo, hi = fig.axes[0].get_xlim()
    assert 20 < hi < 40 and lo == -hi


def test_save_png_is_atomic_and_valid(tmp_path):
    path = tmp_path / "out" / "state.png"
    returned = save_png(path, full_scene(), PHYSICS, half_size=25, dpi=60)
    assert returned == path and path.exists()
    with Image.open(path) as im:
        assert im.format == "PNG"
        w, h = im.size
        assert (w, h) == (round(scene.DEFAULT_FIGSIZE[0] * 60), round(scene.DEFAULT_FIGSIZE[1] * 60))
    assert [p.name for p in path.parent.iterdir()] == ["state.png"]  # no temp file left


def test_save_png_failure_leaves_nothing(tmp_path):
    path = tmp_path / "bad.png"
    with pytest.raises(ValueError):
        save_png(path, full_scene(), PHYSICS, trails={"ugv": np.zeros((3, 2))})
    assert list(tmp_path.iterdir()) == []


def _recorded_episode(steps=12, max_steps=5):
    env = UAVEnv(num_envs=1, n_ugvs=1, n_uavs=2, n_targets=2, n_obstacles=1, max_steps=max_steps, seed=1)
    task = env.task
    recorder = EpisodeRecorder(task)
    task.reset()
    recorder.record()
    rng = np.random.default_rng(0)
    for _ in range(steps):
        result = task.step({"uav": rng.uniform(-1, 1, (1, 2, 2))})
        recorder.record()
        if result.terminated[0] or result.truncated[0]:
            task.reset()
            recorder.record()
    return task, recorder


def test_gif_has_one_frame_per_state(tmp_path):
    task, recorder = _recorded_episode()
    path = tmp_path / "episode.gif"
    save_gif(path, recorder, fps=5, dpi=40)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == len(recorder)
        assert im.info["duration"] == 200 and im.info["loop"] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["episode.gif"]
    # A plain list of states works too (physics given explicitly).
    save_gif(tmp_path / "list.gif", recorder.frames[:4], task.physics, dpi=40)
    with Image.open(tmp_path / "list.gif") as im:
        assert im.n_frames == 4
    with pytest.raises(ValueError, match="physics"):
        save_gif(tmp_path / "x.gif", recorder.frames)
    with pytest.raises(ValueError, match="frame"):
        save_gif(tmp_path / "x.gif", [], task.physics)


def test_trails_restart_at_reset_and_skip_carried_uavs():
    task, recorder = _recorded_episode(steps=8, max_steps=5)
    frames = recorder.frames
    steps = [int(f.steps[0]) for f in frames]
    assert steps == [0, 1, 2, 3, 4, 5, 0, 1, 2, 3]
    assert trails_from_frames(frames, end=4)["ugv"].shape == (5, 1, 2)
    assert trails_from_frames(frames)["ugv"].shape == (4, 1, 2)  # since the reset
    assert trails_from_frames(frames, end=5, length=3)["ugv"].shape == (3, 1, 2)
    uav = trails_from_frames(frames, end=5)["uav"]
    assert np.isnan(uav[0]).all()  # carried at reset
    carried = np.stack([f.uav_status[0] == CARRIED for f in frames[:6]])
    assert np.array_equal(np.isnan(uav[..., 0]), carried)
    np.testing.assert_array_equal(recorder.trails()["ugv"], trails_from_frames(frames)["ugv"])


def test_frame_renderer_matches_rgb_array():
    task, recorder = _recorded_episode(steps=6, max_steps=20)
    frames = recorder.frames
    renderer = FrameRenderer(task.physics, task.world.half_size, zones=recorder.zones, dpi=50)
    for t in (0, 3, 6):
        trails = trails_from_frames(frames, end=t)
        fast = renderer(frames[t], trails=trails)
        slow = rgb_array(frames[t], task.physics, dpi=50, half_size=task.world.half_size, zones=recorder.zones, trails=trails)
        assert fast.shape == slow.shape
        assert (fast != slow).any(axis=-1).mean() < 0.001


@pytest.mark.parametrize("module", [viz.scene, viz.media, viz.plots, viz.intervals])
def test_no_pyplot_no_backend_switch(module):
    source = inspect.getsource(module)
    imports = [line for line in source.splitlines() if line.lstrip().startswith(("import ", "from "))]
    assert not any("pyplot" in line for line in imports) and "matplotlib.use(" not in source
    assert not any(getattr(v, "__name__", "") == "matplotlib.pyplot" for v in vars(module).values())


def test_large_world_keeps_vehicles_visible():
    fig = render_state(full_scene(), PHYSICS, half_size=1000)  # a 2 km mission world: 1 m discs get point markers too
    assert len(by_gid(fig, "ugv_marker")) == 2 and len(by_gid(fig, "uav_marker")) == 1
    assert len(by_gid(render_state(full_scene(), PHYSICS, half_size=25), "ugv_marker")) == 0


def test_the_simulation_layers_do_not_load_viz():
    """viz reads the world's state; importing the world, envs, algorithms or mission loads neither
    viz nor matplotlib (PettingZoo's ``render()`` imports viz when it is first called)."""
    code = ("import sys, meancrft_rl.world, meancrft_rl.envs, meancrft_rl.envs.pettingzoo, meancrft_rl.algos, "
            "meancrft_rl.mission; print(sorted(m for m in sys.modules if m.startswith(('meancrft_rl.viz', 'matplotlib'))))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stdout + done.stderr[-2000:]
