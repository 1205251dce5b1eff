"""What the written figures show: rollout media from the reset on, the mission's zones framed by
the world, training curves of short runs, experiment panels with distinguishable series and
95% intervals; and rollout.py on Hydra."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from hydra import compose, initialize_config_dir  # noqa: E402
from matplotlib.container import BarContainer, ErrorbarContainer  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from meancrft_rl.cli import evaluate, rollout, schema  # noqa: E402
from meancrft_rl.cli.experiments import ExperimentFigure  # noqa: E402
from meancrft_rl.mission import report  # noqa: E402
from meancrft_rl.envs.base import MultiGroupEnv  # noqa: E402
from meancrft_rl.viz import experiment_figure, intervals, scene, select_env, training_curves  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
schema.register()


def _cfg(name, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name=name, overrides=list(overrides))


@pytest.fixture
def saved(monkeypatch):
    """Every figure written through ``Figure.savefig``, in order: what each PNG shows."""
    figures = []
    savefig = Figure.savefig

    def spy(self, *args, **kwargs):
        figures.append(self)
        return savefig(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", spy)
    return figures


def texts(fig) -> str:
    return "\n".join(t.get_text() for t in [*fig.texts, *(t for ax in fig.axes for t in ax.texts)])


# -------------------------------------------------------------------------------- rollout.py
def test_rollout_media_start_at_the_reset_state(tmp_path, monkeypatch):
    resets, drawn = [], {}
    reset, draw = MultiGroupEnv._reset, scene.FrameRenderer.__call__

    def reset_spy(self, *args, **kwargs):
        td = reset(self, *args, **kwargs)
        resets.append(select_env(self.task.state))
        return td

    def draw_spy(self, state, *args, **kwargs):
        drawn.setdefault(self, []).append(state)
        return draw(self, state, *args, **kwargs)

    monkeypatch.setattr(MultiGroupEnv, "_reset", reset_spy)
    monkeypatch.setattr(scene.FrameRenderer, "__call__", draw_spy)
    rollout.run(_cfg("rollout", "episodes=4"), tmp_path)
    assert len(drawn) == 2  # one GIF per env
    for renderer, (first, second, *_) in drawn.items():
        assert int(first.steps[0]) == 0 and int(second.steps[0]) == 1
        assert any(np.array_equal(first.ugv_pos, r.ugv_pos) and np.array_equal(first.uav_pos, r.uav_pos)
                   and np.array_equal(first.obstacle_pos, r.obstacle_pos) for r in resets), "first frame is no reset state"
        # The second frame continues the first: the same scenario, every UGV at most one step away.
        np.testing.assert_array_equal(first.obstacle_pos, second.obstacle_pos)
        step = renderer.physics.ugv_max_speed * renderer.physics.dt
        assert np.linalg.norm(second.ugv_pos - first.ugv_pos, axis=-1).max() <= step + 1e-6


def test_rollout_config_keeps_the_documented_defaults():
    cfg = _cfg("rollout")
    assert (cfg.episodes, cfg.seed, cfg.threads) == (500, 0, 1)
    with pytest.raises(Exception, match="episodes"):
        _cfg("rollout", "episodes=many")  # the schema types the keys
    with pytest.raises(ValueError, match="episodes must be positive"):
        rollout.run(_cfg("rollout", "episodes=0"), Path("unused"))


def test_rollout_py_runs_on_hydra(tmp_path):
    done = subprocess.run([sys.executable, "rollout.py", "episodes=4", f"hydra.run.dir={tmp_path}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "| ugv_env | 4 |" in done.stdout and "| uav_env | 4 |" in done.stdout
    assert json.loads((tmp_path / "summary.json").read_text())["uav_env"]["episodes"] == 4
    for name in ("ugv_state.png", "ugv_episode.gif", "uav_state.png", "uav_episode.gif"):
        assert (tmp_path / name).stat().st_size > 1000


# ------------------------------------------------------------------------------- mission media
@pytest.mark.parametrize("env, half", [("fast", 150.0), ("paper", 1000.0)])
def test_zones_picture_is_framed_by_the_world(tmp_path, saved, env, half):
    cfg = _cfg("evaluate", f"env={env}", "env.mission.max_steps=3", "mission.controllers=[scripted]")
    mission = evaluate.mission_config(cfg)
    report.mission_media(mission, evaluate.methods(cfg)[0], "scripted", (), evaluate.training_layouts(cfg.env),
                           tmp_path, seed=0)
    ax = saved[0].axes[0]  # zones.png (the GIF is drawn without savefig)
    arena = [p for p in ax.patches if p.get_gid() == "arena"]
    assert len(arena) == 1 and (arena[0].get_x(), arena[0].get_width()) == (-half, 2 * half)
    assert ax.get_xlim() == pytest.approx((-1.06 * half, 1.06 * half))


# ------------------------------------------------------------------------------ training curves
def test_a_run_without_finished_episodes_says_so(tmp_path, saved):
    rows = [{"frames": 512, "updates": 4, "fps": 900.0, "episodes": 0, "reward_mean": -0.2}]
    training_curves(tmp_path / "curve.png", {"mappo": rows}, title="MAPPO UGV training")
    assert "No episode finished in the 512 frames of this run" in texts(saved[-1])
    training_curves(tmp_path / "none.png", {"mappo": []})
    assert "No training iteration finished" in texts(saved[-1])
    assert (tmp_path / "curve.png").stat().st_size > 0


def test_training_curve_shows_success_and_evaluations(tmp_path, saved):
    rows = [{"frames": 256, "episodes": 0},  # an iteration in which no episode finished
            {"frames": 512, "episodes": 8, "episode_return": -3.0, "success": 0.25}]
    evaluations = [(512, {"info": {"steps": 30.0}, "ugv": {"mean_reward": -2.0, "std_reward": 1.0}, "success_rate": 0.4,
                          "episodes": 20})]  # evaluate_policy's result
    training_curves(tmp_path / "curve.png", {"mappo": rows}, {"mappo": evaluations})
    ret, success = saved[-1].axes
    assert success.get_ylabel() == "success rate" and "No episode" not in texts(saved[-1])
    for ax, training, evaluated in ((ret, -3.0, -2.0), (success, 0.25, 0.4)):
        (line,) = ax.lines[:1]
        assert list(line.get_ydata()) == [training] and line.get_marker() == "o"  # one point still shows
        (bars,) = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        assert list(bars.lines[0].get_ydata()) == [evaluated]
        (segment,) = bars.lines[2][0].get_segments()
        assert segment[0, 1] < evaluated < segment[1, 1]  # a 95% interval around it
    lo, hi = intervals.wilson(0.4, 20)
    np.testing.assert_allclose(success.containers[0].lines[2][0].get_segments()[0][:, 1], [lo, hi])


def test_evaluations_of_an_env_without_success_draw_their_returns_and_no_success_point(tmp_path, saved):
    evaluations = [(512, {"runner": {"mean_reward": -2.0, "std_reward": 1.0}, "success_rate": float("nan"),
                          "episodes": 20})]  # evaluate_policy on an env with no ("info", "success")
    training_curves(tmp_path / "curve.png", {"mappo": []}, {"mappo": evaluations})
    ret, success = saved[-1].axes
    (bars,) = [c for c in ret.containers if isinstance(c, ErrorbarContainer)]
    assert list(bars.lines[0].get_ydata()) == [-2.0]
    assert np.isnan(success.containers[0].lines[0].get_ydata()).all()


def test_benchmark_curves_without_success_keep_one_panel(tmp_path, saved):
    rows = [{"frames": f, "episode_return": f / 1e3} for f in range(0, 5000, 100)]  # benchmarks/learning.py's mean curves
    training_curves(tmp_path / "curve.png", {"MAPPO": rows})
    (ax,) = saved[-1].axes
    assert len(ax.lines) == 1 and ax.lines[0].get_marker() in ("None", None, "")  # long curves have no markers


# --------------------------------------------------------------------------- experiment figures
def _metrics(steps=300.0, collisions=40.0, completion=0.5, accuracy=0.8, episodes=50, steps_std=None):
    return {"steps_per_episode": steps, "steps_per_episode_std": steps_std, "collisions_per_1k": {"total": collisions},
            "completion_rate": completion, "accuracy": accuracy, "episodes": episodes}


def _sweep(sweep_dir: Path, jobs, x="env.mission.n_targets", xlabel="number of targets"):
    """Job folders as Hydra leaves them (``config.yaml``, ``metrics.json``), then the callback."""
    for i, (config, metrics) in enumerate(jobs):
        job = sweep_dir / str(i)
        job.mkdir(parents=True)
        OmegaConf.save(OmegaConf.create(config), job / "config.yaml")
        (job / "metrics.json").write_text(json.dumps(metrics))
    ExperimentFigure("figure", x, xlabel).on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep_dir)}}}))


def _series(ax, method, kind=ErrorbarContainer):
    (container,) = [c for c in ax.containers if isinstance(c, kind) and c.get_label() == method]
    return container


def test_overlapping_series_stay_distinguishable_with_error_bars(tmp_path, saved):
    same = _metrics()
    _sweep(tmp_path, [({"env": {"mission": {"n_targets": n}}}, {"meancrft/scripted": same, "iadrl/scripted": same})
                      for n in (4, 6, 8)])
    fig = saved[-1]
    steps, collisions, completion, accuracy = fig.axes
    for ax in fig.axes:
        a, b = _series(ax, "meancrft/scripted").lines[0], _series(ax, "iadrl/scripted").lines[0]
        assert a.get_marker() != b.get_marker() and a.get_linestyle() != b.get_linestyle()
        assert (np.abs(a.get_xdata() - b.get_xdata()) > 0).all() and (a.get_alpha() or 1) < 1
        assert np.allclose(a.get_xdata(), [4, 6, 8], atol=0.5)
    for ax, lo, hi in ((completion, *intervals.wilson(0.5, 50)), (accuracy, *intervals.wilson(0.8, 50)),
                       (collisions, *intervals.poisson(2, 0.05))):
        segments = _series(ax, "iadrl/scripted").lines[2][0].get_segments()
        np.testing.assert_allclose([s[:, 1] for s in segments], [[lo, hi]] * 3)
    assert not any(len(s) for s in _series(steps, "iadrl/scripted").lines[2][0].get_segments())  # no spread: a mean
    caption = texts(fig)
    assert "95% confidence intervals" in caption and "Wilson" in caption and "Poisson" in caption
    assert "steps per episode of one run: none" in caption and "50 episodes per run, 1 run per point" in fig.get_suptitle()


def test_steps_of_one_run_get_the_t_interval_of_its_completed_episodes(tmp_path, saved):
    # 0.5 of 50 episodes completed: 25 steps counts, mean 300, sd 20; t(24, 0.975) = 2.0639 -> 300 -/+ 8.256.
    _sweep(tmp_path, [({"env": {"mission": {"n_targets": n}}}, {"meancrft/scripted": _metrics(steps_std=20.0)})
                      for n in (4, 6)])
    fig = saved[-1]
    segments = _series(fig.axes[0], "meancrft/scripted").lines[2][0].get_segments()
    np.testing.assert_allclose([s[:, 1] for s in segments], [[291.744, 308.256]] * 2, atol=1e-3)
    assert "Student-t interval of the mean over its completed episodes" in texts(fig)
    assert "steps per episode of one run: none" not in texts(fig)
    csv_rows = list(csv.DictReader((tmp_path / "figure.csv").open()))
    assert [float(r["steps_per_episode_std"]) for r in csv_rows] == [20.0, 20.0]


def test_seeds_give_t_intervals_over_runs(tmp_path, saved):
    jobs = [({"env": {"mission": {"n_targets": n}}, "seed": seed}, {"meancrft/scripted": _metrics(steps=300.0 + 10 * seed)})
            for n in (4, 6) for seed in (0, 1, 2)]
    _sweep(tmp_path, jobs)
    fig = saved[-1]
    series = _series(fig.axes[0], "meancrft/scripted")
    np.testing.assert_allclose(series.lines[0].get_ydata(), [310.0, 310.0])
    lo, hi = intervals.t_interval([300.0, 310.0, 320.0])
    np.testing.assert_allclose([s[:, 1] for s in series.lines[2][0].get_segments()], [[lo, hi]] * 2)
    assert "Student-t interval over the runs" in texts(fig) and "3 runs per point" in fig.get_suptitle()


def test_runs_that_agree_keep_the_interval_of_their_pooled_episodes():
    from meancrft_rl.viz.plots import metric_interval

    runs = [{"completion_rate": 0.0, "collisions_per_1k": 10.0, "accuracy": 0.5, "episodes": 100} for _ in range(3)]
    # Three seeds at exactly 0: a t-interval of zero width; the 300 episodes pooled still bound the rate.
    assert metric_interval("completion_rate", runs) == (0.0, 0.0, pytest.approx(intervals.wilson(0.0, 300)[1]), "t")
    assert metric_interval("collisions_per_1k", runs)[1:3] == pytest.approx(intervals.poisson(3, 0.3))
    spread = [{**runs[0], "completion_rate": rate} for rate in (0.1, 0.5, 0.9)]
    mean, lo, hi, kind = metric_interval("completion_rate", spread)
    t_lo, t_hi = intervals.t_interval([0.1, 0.5, 0.9])  # -0.49, 1.49: wider than the pooled one, clipped to [0, 1]
    assert (mean, lo, hi, kind) == (pytest.approx(0.5), 0.0, 1.0, "t") and t_lo < 0 and t_hi > 1
    steps = [{"steps_per_episode": s, "episodes": 100} for s in (300.0, 310.0, 320.0)]
    assert metric_interval("steps_per_episode", steps)[1:3] == pytest.approx(intervals.t_interval([300.0, 310.0, 320.0]))
    # Three seeds at 300 steps, sd 20 over 25 completed each: the 75 episodes pooled (sd sqrt(3 * 24 * 400 / 74)), t(74) = 1.9925.
    agree = [{"steps_per_episode": 300.0, "steps_per_episode_std": 20.0, "completion_rate": 0.25, "episodes": 100}] * 3
    half = 1.9925 * (3 * 24 * 400 / 74) ** 0.5 / 75 ** 0.5
    assert metric_interval("steps_per_episode", agree) == (300.0, pytest.approx(300 - half, abs=1e-3),
                                                           pytest.approx(300 + half, abs=1e-3), "t")
    # Two seeds of 10 completed each, means 100 and 200, sd 10: pooled sd sqrt((2 * 9 * 100 + 2 * 10 * 50 ** 2) / 19).
    apart = [{"steps_per_episode": m, "steps_per_episode_std": 10.0, "completion_rate": 0.1, "episodes": 100}
             for m in (100.0, 200.0)]
    from meancrft_rl.viz.plots import _pooled_steps_interval
    half = 2.0930 * ((1800 + 50000) / 19) ** 0.5 / 20 ** 0.5
    assert _pooled_steps_interval(apart) == pytest.approx((150 - half, 150 + half), abs=1e-2)
    one = {"uavs_lost": 0.5, "completion_time": 900.0, **agree[0]}   # a spread of steps says nothing of the rest
    assert metric_interval("uavs_lost", [one])[3] == "none" and metric_interval("completion_time", [one])[3] == "none"
    lost = [{"uavs_lost": n, "episodes": 100} for n in (0.5, 6.0)]  # two seeds far apart: t's lower end < 0
    assert intervals.t_interval([0.5, 6.0])[0] < 0
    assert metric_interval("uavs_lost", lost)[1:3] == (0.0, pytest.approx(intervals.t_interval([0.5, 6.0])[1]))


def test_vehicle_mixes_are_hatched_bars_with_error_bars(tmp_path, saved):
    jobs = [({"coalition": {"n_ugvs": g, "n_uavs": a}}, {"meancrft/scripted": _metrics(), "iadrl/scripted": _metrics()})
            for g, a in ((2, 6), (2, 8))]
    _sweep(tmp_path, jobs, x=["coalition.n_ugvs", "coalition.n_uavs"], xlabel="UGVs-UAVs")
    completion = saved[-1].axes[2]
    assert [t.get_text() for t in completion.get_xticklabels()] == ["2-6", "2-8"]
    a, b = _series(completion, "meancrft/scripted", BarContainer), _series(completion, "iadrl/scripted", BarContainer)
    assert a.patches[0].get_hatch() != b.patches[0].get_hatch()
    segments = b.errorbar.lines[2][0].get_segments()
    np.testing.assert_allclose([s[:, 1] for s in segments], [intervals.wilson(0.5, 50)] * 2)


def test_long_category_names_slant_and_short_ones_stay_level():
    from meancrft_rl.viz.plots import experiment_panels

    def ticks(names):
        rows = [{"x": x, "method": "m/scripted", "steps_per_episode": 10.0, "collisions_per_1k": 0.0,
                 "completion_rate": 1.0, "accuracy": 1.0, "episodes": 5} for x in names]
        return experiment_panels(rows, "", "t").axes[0].get_xticklabels()

    assert {t.get_rotation() for t in ticks(["0 paper", "1 +zoning", "2 +zone_order"])} == {35.0}
    assert {t.get_rotation() for t in ticks(["2-6", "2-8"])} == {0.0}


def test_intervals_match_known_values():
    np.testing.assert_allclose(intervals.wilson(0.5, 100), (0.4038, 0.5962), atol=1e-4)
    assert intervals.wilson(0.0, 20)[0] == 0.0 and intervals.wilson(0.0, 20)[1] == pytest.approx(0.1611, abs=1e-4)
    for rate in (307, -0.1, float("nan")):  # a count instead of a rate, a negative one, a missing one
        with pytest.raises(ValueError, match="rate must be a share in"):
            intervals.wilson(rate, 500)
    np.testing.assert_allclose(intervals.poisson(0), (0.0, 3.6889), atol=1e-4)
    np.testing.assert_allclose(intervals.poisson(10, 2.0), (4.7954 / 2, 18.3904 / 2), atol=1e-4)
    np.testing.assert_allclose(intervals.t_interval([1.0, 2.0, 3.0]), (2 - 2.4841, 2 + 2.4841), atol=1e-4)
    with pytest.raises(ValueError, match="at least 2 runs"):
        intervals.t_interval([1.0])
    np.testing.assert_allclose(intervals.t_mean(2.0, 1.0, 3), intervals.t_interval([1.0, 2.0, 3.0]))  # sd 1 of 3
    with pytest.raises(ValueError, match="at least 2 samples"):
        intervals.t_mean(1.0, 0.0, 1)


def test_rates_of_zero_and_one_draw_without_negative_error_bars(tmp_path):
    # The Wilson bounds of 0 and 1 over a few episodes can round to just inside the value.
    rows = [{"x": str(x), "method": "m/scripted", "steps_per_episode": None, "collisions_per_1k": 0.0,
             "completion_rate": rate, "accuracy": rate, "episodes": 3} for x, rate in ((10, 0.0), (15, 1.0), (20, 1 / 3))]
    path = tmp_path / "sweep.png"
    experiment_figure(rows, path, "zone radius R (m)", "edge rates")
    assert path.stat().st_size > 0
