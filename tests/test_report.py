"""The sweep report: seeds of a setting aggregated into means with 95% t-intervals, tables and curves."""

import csv
import json

import pytest
import yaml

from meancrft_rl import report


def job(sweep, name, overrides, success, completion, curve):
    folder = sweep / name
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    stage = {"success_rate": success, "accuracy": 1.0, "mean_steps": 40.0, "uavs_lost": 0.0,
             "collisions_per_1k": {"agent_agent": 10.0, "agent_obstacle": 20.0, "total": 30.0}}
    mission = {"completion_rate": completion, "accuracy": 0.9, "steps_per_episode": None, "completion_time": 900.0,
               "uavs_lost": 0.5, "collisions_per_1k": {"agent_agent": 0.0, "agent_obstacle": 0.0, "total": 0.0}}
    (folder / "results.json").write_text(json.dumps({"ugv": stage, "mission": {"meancrft/mappo": mission}}))
    with open(folder / "metrics_ugv.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["frames", "success"])
        writer.writeheader()
        writer.writerows({"frames": frames, "success": value} for frames, value in curve)


@pytest.fixture
def sweep(tmp_path):
    job(tmp_path, "0", ["algo=mappo", "seed=0"], 0.5, 0.8, [(100, 0.0), (200, 0.5)])
    job(tmp_path, "1", ["algo=mappo", "seed=1"], 0.7, 1.0, [(100, 0.2), (200, 0.7)])
    job(tmp_path, "2", ["algo=maddpg", "seed=0"], 0.9, 0.6, [(150, 0.9)])
    return tmp_path


def test_seeds_of_a_setting_are_one_row_with_a_t_interval(sweep):
    table = {(r["setting"], r["source"], r["metric"]): r for r in report.rows(sweep)}
    mappo = table["algo=mappo", "stage/ugv", "success_rate"]
    # mean 0.6, sample std 0.1414, t(0.975, 1 dof) = 12.706: half-width 12.706 * 0.1414 / sqrt(2) = 1.2706
    assert mappo["mean"] == pytest.approx(0.6) and mappo["seeds"] == 2
    assert (mappo["ci_low"], mappo["ci_high"]) == pytest.approx((0.6 - 1.2706, 0.6 + 1.2706), abs=1e-3)
    assert table["algo=mappo", "mission/meancrft/mappo", "completion_rate"]["mean"] == pytest.approx(0.9)
    assert table["algo=mappo", "stage/ugv", "collisions_per_1k"]["mean"] == 30.0  # the total
    assert table["algo=mappo", "mission/meancrft/mappo", "steps_per_episode"]["mean"] is None  # never completed
    single = table["algo=maddpg", "stage/ugv", "success_rate"]
    assert single["mean"] == 0.9 and single["ci_low"] is None and single["seeds"] == 1


def test_the_report_writes_tables_and_banded_curves(sweep, capsys):
    report.main([str(sweep)])
    assert "summary.md" in capsys.readouterr().out
    text = (sweep / "summary.md").read_text()
    assert "## algo=mappo" in text and "0.6 [-0.671, 1.87]" in text and "0.9 (1 seed)" in text
    assert len(list(csv.DictReader((sweep / "summary.csv").open()))) == len(report.rows(sweep))
    assert (sweep / "summary_ugv.png").stat().st_size > 0 and not (sweep / "summary_uav.png").exists()
    frames, mean, half = report.curves(sweep, "ugv")["algo=mappo"]
    assert frames.tolist() == [100, 200] and mean.tolist() == pytest.approx([0.1, 0.6])
    assert half[0] == pytest.approx(12.706 * 0.1414 / 2 ** 0.5, rel=1e-3)


def test_a_folder_without_jobs_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="holds no Hydra job folders"):
        report.rows(tmp_path)
