"""Checkpoints: loading runs no code from the file, knows what the observation columns mean, and
refuses malformed payloads with a message that names the problem."""

import pickle

import pytest
import torch

from meancrft_rl.algos import MADDPG, MAPPO, load_model
from meancrft_rl.algos.checkpoint import FORMAT_VERSION
from meancrft_rl.envs import UGVEnv
from meancrft_rl.world import PhysicsConfig

torch.set_num_threads(1)
TINY_MAPPO = dict(frames_per_batch=64, minibatch_size=32, epochs=1, hidden=(16,))
TINY_MADDPG = dict(frames_per_batch=64, batch_size=32, buffer_size=256, warmup_frames=0, gradient_steps=1, hidden=(16,))


def env(**kwargs):
    return UGVEnv(**{"num_envs": 8, "n_ugvs": 2, "n_targets": 2, "n_obstacles": 3, "n_terrain": 1, "max_steps": 10,
                     **kwargs})


@pytest.fixture(params=[(MAPPO, TINY_MAPPO), (MADDPG, TINY_MADDPG)], ids=["mappo", "maddpg"])
def saved(request, tmp_path):
    cls, hyper = request.param
    model = cls(env(), "ugv", verbose=0, **hyper).learn(64)
    return cls, model, model.save(tmp_path / "model.pt")


def rewrite(path, change):
    payload = torch.load(path, weights_only=True)
    change(payload)
    torch.save(payload, path)
    return path


# -------------------------------------------------------------------------- observation layout
def test_a_layout_with_the_same_size_but_another_meaning_is_refused(saved):
    cls, model, path = saved
    other = env(n_obstacles=2, n_terrain=2)  # 38 columns too, different blocks
    assert other.observation_spec["ugv", "observation"].shape == env().observation_spec["ugv", "observation"].shape
    with pytest.raises(ValueError, match=r"observation block 4: model has 'obstacles' \(3 x .*environment has 'obstacles' \(2 x"):
        cls.load(path, env=other)
    with pytest.raises(ValueError, match="observation layout"):
        load_model(path, env=other)
    assert cls.load(path, env=env()).observation_layout == model.observation_layout


def test_the_checkpoint_records_the_layout_by_block(saved):
    _, model, path = saved
    layout = torch.load(path, weights_only=True)["observation_layout"]
    assert [b["name"] for b in layout] == [b.name for b in env().observation_layout("ugv").blocks]
    assert layout[4] == {"name": "obstacles", "slots": 3, "fields": ["dir_x", "dir_y", "gap", "present"], "scale": 5.0}
    assert load_model(path).observation_layout == layout == model.observation_layout


def test_a_model_refuses_a_world_of_other_observation_scales_and_reads_its_own(saved):
    cls, model, path = saved
    finer = env(physics=PhysicsConfig(clearance_range=3.0))
    with pytest.raises(ValueError, match=r"'obstacles' \(3 x .*5 m per unit\), environment has .*3 m per unit.*"
                                         r"PhysicsConfig.sensing_range and clearance_range"):
        cls.load(path, env=finer)
    with pytest.raises(ValueError, match="3 m per unit"):
        model.set_env(finer)
    trained_finer = cls(finer, "ugv", verbose=0, **(TINY_MAPPO if cls is MAPPO else TINY_MADDPG))
    scales = {b["name"]: b["scale"] for b in trained_finer.observation_layout}
    assert scales["obstacles"] == scales["others"] == 3.0 and scales["targets"] == 20.0 and scales["self_velocity"] is None
    cls.load(trained_finer.save(path.with_name("finer.pt")), env=env(physics=PhysicsConfig(clearance_range=3.0)))


def test_a_checkpoint_recorded_without_scales_loads_at_any_scale(saved):
    cls, model, path = saved

    def drop_scales(payload):
        payload["observation_layout"] = [{k: v for k, v in b.items() if k != "scale"} for b in payload["observation_layout"]]
    rewrite(path, drop_scales)
    finer = env(physics=PhysicsConfig(clearance_range=3.0))
    assert cls.load(path, env=finer).predict(finer.reset())["ugv", "action"].shape == (8, 2, 2)
    with pytest.raises(ValueError, match=r"observation block 4: model has 'obstacles' \(3 x"):  # the rest is checked
        cls.load(path, env=env(n_obstacles=2, n_terrain=2))


# ------------------------------------------------------------------------------ no code runs
class _WritesAFile:
    def __init__(self, target):
        self.target = target

    def __reduce__(self):  # unpickling this would create the file
        return (open, (self.target, "w"))


@pytest.mark.parametrize("where", ["model", "replay buffer"])
def test_loading_runs_no_code_from_the_file(tmp_path, where):
    target = tmp_path / "pwned"
    path = tmp_path / "evil.pt"
    payload = {"format_version": FORMAT_VERSION, "algorithm": "MAPPO", "exploit": _WritesAFile(str(target))}
    torch.save(payload, path)
    with open(tmp_path / "check.pkl", "wb") as f:  # the payload is live: plain unpickling writes the file
        pickle.dump(_WritesAFile(str(tmp_path / "live")), f)
    with open(tmp_path / "check.pkl", "rb") as f:
        pickle.load(f).close()
    assert (tmp_path / "live").exists()

    with pytest.raises(ValueError, match="cannot read"):
        if where == "model":
            load_model(path)
        else:
            MADDPG(env(), "ugv", verbose=0, **TINY_MADDPG).load_replay_buffer(path)
    assert not target.exists()


# ---------------------------------------------------------------------------- malformed files
@pytest.mark.parametrize("change, message", [
    (lambda p: p.update(format_version=99), "format_version 99"),
    (lambda p: p.update(format_version=1), "format_version 1"),
    (lambda p: p.pop("spec"), r"lacks \['spec'\]"),
    (lambda p: p.update(spec="nonsense"), "has no spec"),
    (lambda p: p.update(parameters={}), "holds no parameters"),
    (lambda p: p["parameters"].pop("module/actor"), "missing"),
    (lambda p: p["parameters"].update({"module/extra": {}}), "unexpected"),
])
def test_malformed_checkpoints_are_refused_with_the_reason(saved, change, message):
    cls, _, path = saved
    rewrite(path, change)
    with pytest.raises(ValueError, match=message):
        cls.load(path)


def test_non_finite_and_misshapen_weights_are_refused(saved):
    cls, _, path = saved

    def poison(payload):
        state = payload["parameters"]["module/actor"]
        name = next(k for k, v in state.items() if v.is_floating_point())
        state[name] = state[name].clone().fill_(float("nan"))

    rewrite(path, poison)
    with pytest.raises(ValueError, match="non-finite"):
        cls.load(path)


def test_weights_of_the_wrong_shape_are_refused(saved):
    cls, _, path = saved

    def reshape(payload):
        state = payload["parameters"]["module/critic"]
        name = next(k for k, v in state.items() if v.is_floating_point() and v.ndim >= 1)
        state[name] = torch.zeros(*state[name].shape[:-1], state[name].shape[-1] + 1)

    rewrite(path, reshape)
    with pytest.raises(ValueError, match="do not fit this model"):
        cls.load(path)


def test_a_file_that_is_not_a_checkpoint_is_refused(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot read a checkpoint"):
        load_model(tmp_path / "junk.pt")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a meancrft_rl checkpoint"):
        load_model(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="no checkpoint at"):
        load_model(tmp_path / "missing.pt")
