"""The programs as installed: configs inside the package, console scripts beside the root
scripts, --help texts that describe the program, presets offered only where they belong."""

import shutil
import subprocess
import sys
import zipfile
from importlib.resources import files
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = {"train": "meancrft-train", "evaluate": "meancrft-evaluate", "rollout": "meancrft-rollout"}


def run(cmd, cwd, timeout=120):
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_the_configs_ship_inside_the_package():
    conf = files("meancrft_rl.conf")
    for name in ("config.yaml", "evaluate.yaml", "algo/mappo.yaml", "env/paper.yaml", "experiment/targets.yaml"):
        assert (conf / name).is_file(), name
    assert (ROOT / "conf").resolve() == Path(str(conf)).resolve()  # the repository's conf/ is the same folder


def test_the_wheel_carries_the_configs(tmp_path):
    proc = run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path),
                str(ROOT)], cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    names = zipfile.ZipFile(next(tmp_path.glob("*.whl"))).namelist()
    assert "meancrft_rl/conf/config.yaml" in names and "meancrft_rl/conf/algo_preset/maddpg_paper.yaml" in names
    assert "meancrft_rl/conf/hydra/launcher/slurm.yaml" in names
    assert {f"meancrft_rl/zoo/mappo/{f}" for f in ("ugv_model.pt", "uav_model.pt", "meta.json")} <= set(names)
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(next(tmp_path.glob("*.whl"))).read(entry_points).decode()
    assert all(f"{script} = meancrft_rl.cli.{program}:main" in text for program, script in PROGRAMS.items())


@pytest.mark.parametrize("program", sorted(PROGRAMS))
@pytest.mark.parametrize("how", ["console script", "root script"])
def test_help_describes_the_program_and_hides_the_schemas(tmp_path, program, how):
    if how == "console script":
        script = shutil.which(PROGRAMS[program])
        assert script is not None, f"{PROGRAMS[program]} is not installed (pip install -e .)"
        cmd, cwd = [script, "--help"], tmp_path  # anywhere: the configs come from the package
    else:
        cmd, cwd = [sys.executable, f"{program}.py", "--help"], ROOT
    proc = run(cmd, cwd)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.startswith(f"meancrft-{program} (python {program}.py): ")
    assert "_schema" not in out and ("env: fast, paper" in out) == (program != "rollout")
    assert ("experiment: mixes, radius, targets" in out) == (program == "evaluate")


def test_train_refuses_an_experiment_preset(tmp_path):
    proc = run([sys.executable, "train.py", "+experiment=targets", f"hydra.run.dir={tmp_path}"], ROOT)
    assert proc.returncode != 0 and "Key 'experiment' not in 'TrainSchema'" in proc.stderr + proc.stdout
    assert not list(tmp_path.glob("*.pt"))


def test_a_two_job_sweep_runs_through_submitits_local_launcher(tmp_path):
    """The launcher a Slurm sweep uses (hydra/launcher=slurm is submitit_slurm), run locally."""
    tiny = ["total_timesteps=512", "env.ugv.num_envs=32", "env.eval_num_envs=16", "eval_episodes=16", "eval_freq=512",
            "progress_bar=false", "env.ugv.max_steps=30", "algo.hyperparameters.frames_per_batch=512",
            "algo.hyperparameters.minibatch_size=256", "algo.hyperparameters.epochs=1", "collector.asynchronous=false"]
    proc = run([sys.executable, "train.py", "-m", "group=ugv", "seed=0,1", "hydra/launcher=submitit_local",
                "hydra.launcher.timeout_min=10", *tiny, f"hydra.sweep.dir={tmp_path}"], ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Submitit 'local' sweep" in proc.stdout + proc.stderr
    for job, seed in (("0", 0), ("1", 1)):
        assert (tmp_path / job / "ugv_model.pt").is_file() and f"seed: {seed}" in (tmp_path / job / "config.yaml").read_text()


def test_the_cluster_launcher_configs_ship_with_the_package():
    launchers = files("meancrft_rl.conf") / "hydra" / "launcher"
    assert "submitit_slurm" in (launchers / "slurm.yaml").read_text() and "- ray" in (launchers / "ray.yaml").read_text()
