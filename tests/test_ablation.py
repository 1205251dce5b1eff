"""The ablation from preset=paper to meancrft_plus: its steps add one improvement each, and one
call writes the table, the CSV and the figure."""

import csv
import dataclasses

import pytest

from meancrft_rl import ablation
from meancrft_rl.mission import METHODS, MissionConfig
from meancrft_rl.mission.config import SWITCHES, method
from meancrft_rl.mission.scenario import MissionScenarioConfig

from test_evaluate_cli import trained_run  # noqa: F401 (a fixture)

TINY = MissionScenarioConfig(world_size=120.0, n_ugvs=2, n_uavs=4, n_targets=4, n_clusters=1, cluster_radius=8.0,
                             obstacles_per_cluster=(0, 1), terrain_per_cluster=0)


def test_the_steps_start_at_the_paper_and_add_one_switch_each():
    steps = ablation.STEPS
    assert steps[0].method == "meancrft" and steps[0].models == "paper" and not steps[0].recovering
    for before, after, switch in zip(steps, steps[1:], SWITCHES):
        assert after.method == f"{before.method}+{switch.name}" and after.models == "paper"
    last_mission = steps[len(SWITCHES)]
    assert dataclasses.replace(method(last_mission.method), name="meancrft_plus") == METHODS["meancrft_plus"]
    rest = steps[len(SWITCHES) + 1:]
    assert [(s.method, s.models, s.recovering, s.placement) for s in rest] == [
        ("meancrft_plus", "paper", True, "uniform"), ("meancrft_plus", "learn", True, "uniform"),
        ("meancrft_plus", "learn", True, "clustered")]


def test_the_world_is_the_paper_presets():
    config, cfg = ablation.mission_world("uniform")
    s = config.scenario
    assert (s.world_size, s.target_placement, s.n_targets, s.n_ugvs, s.n_uavs, config.zone_radius) == (
        2000.0, "uniform", 10, 2, 8, 25.0)
    assert ablation.mission_world("clustered")[0].scenario.target_placement == "clustered"


def test_one_call_writes_the_table_the_csv_and_the_figure(trained_run, tmp_path, monkeypatch):
    monkeypatch.setattr(ablation, "mission_world",
                        lambda placement: (MissionConfig(dataclasses.replace(TINY, target_placement=placement),
                                                         zone_radius=12.0, max_steps=100), None))
    rows = ablation.run_ablation([trained_run], [trained_run], episodes=2, scripted=True, out=tmp_path)
    mission_steps = len(SWITCHES) + 1
    assert len(rows) == len(ablation.STEPS) + mission_steps  # every step learned, the mission steps also scripted
    assert {r["method"] for r in rows} == {"mappo", "scripted"}
    assert [r["step"] for r in rows if r["method"] == "scripted"] == list(range(mission_steps))
    saved = list(csv.DictReader((tmp_path / "ablation.csv").open()))
    assert len(saved) == len(rows) and all(0.0 <= float(r["completion_rate"]) <= 1.0 for r in saved)
    table = (tmp_path / "ablation.md").read_text()
    assert table.count("\n") == 2 + len(ablation.STEPS) + mission_steps
    assert "| 0. paper (preset=paper) | mappo | 1 × 2 |" in table
    assert (tmp_path / "ablation.png").stat().st_size > 0
    # Calls made side by side (one per seed) join into one table: two runs per learned step.
    joined = ablation.combine([tmp_path, tmp_path], tmp_path / "joined")
    assert len(joined) == 2 * len(rows) and joined[0]["completion_rate"] == rows[0]["completion_rate"]
    assert "| 0. paper (preset=paper) | mappo | 2 × 2 |" in (tmp_path / "joined" / "ablation.md").read_text()


def test_jobs_side_by_side_give_the_rows_of_one(trained_run, tmp_path, monkeypatch):
    """Each pair's episodes are shared between the processes of evaluate_methods, the models loaded in the caller."""
    monkeypatch.setattr(ablation, "mission_world",
                        lambda placement: (MissionConfig(dataclasses.replace(TINY, target_placement=placement),
                                                         zone_radius=12.0, max_steps=60), None))
    one, two = (ablation.run_ablation([trained_run], [trained_run], episodes=2, scripted=True, jobs=n) for n in (1, 2))
    drop = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    assert drop(two) == drop(one) and len(one) == len(ablation.STEPS) + len(SWITCHES) + 1


def test_bad_inputs_are_named(tmp_path, capsys):
    with pytest.raises(ValueError, match="nothing to evaluate"):
        ablation.run_ablation([], [], episodes=2)
    with pytest.raises(ValueError, match="is not a train.py run"):
        ablation.run_ablation([tmp_path], [], episodes=2)
    with pytest.raises(ValueError, match="jobs must be a positive integer, got 0"):
        ablation.run_ablation([], [], episodes=2, scripted=True, jobs=0)
    with pytest.raises(ValueError, match="holds no ablation.csv"):
        ablation.combine([tmp_path], tmp_path / "out")
    with pytest.raises(SystemExit):
        ablation.main(["--scripted", "--threads", "0"])
    assert "--threads must be a positive integer, got 0" in capsys.readouterr().err
