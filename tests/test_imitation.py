"""Imitation of a teacher (``teacher=``, ``imitation_coef``, ``imitation_coef_end``,
``imitation_frames``), shared by MADDPG and MAPPO: the weight schedule, the loss against
hand-computed numbers, that it pulls the policy to the teacher, and its errors."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict

torch.set_num_threads(1)

from tensordict.nn import TensorDictModule  # noqa: E402
from torch import nn  # noqa: E402

from meancrft_rl.algos import MADDPG, MAPPO  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402
from meancrft_rl.policies import ScriptedPolicy  # noqa: E402

FAST = {
    MAPPO: dict(frames_per_batch=128, minibatch_size=64, epochs=2),
    MADDPG: dict(batch_size=64, buffer_size=2_000, frames_per_batch=64, gradient_steps=2, warmup_frames=64,
                 hidden=(32, 32)),
}
TEACHER_ACTION = (0.6, -0.3)


class _Constant(nn.Module):
    def __init__(self, action):
        super().__init__()
        self.register_buffer("action", torch.tensor(action))

    def forward(self, observation):
        return self.action.expand(*observation.shape[:-1], len(self.action))


def constant_teacher(action=TEACHER_ACTION, key=("ugv", "action")):
    return TensorDictModule(_Constant(action), in_keys=[("ugv", "observation")], out_keys=[key])


def small_env(seed=0):
    return UGVEnv(num_envs=16, n_ugvs=2, n_targets=1, n_obstacles=1, n_terrain=0, max_steps=20, seed=seed)


@pytest.mark.parametrize("cls", [MAPPO, MADDPG])
@pytest.mark.parametrize("end, expected", [(0.0, [2.0, 1.5, 0.0, 0.0]), (0.4, [2.0, 1.6, 0.4, 0.4])])
def test_weight_goes_linearly_to_its_end_value(cls, end, expected):
    model = cls(small_env(), "ugv", teacher=constant_teacher(), verbose=0, imitation_coef=2.0,
                imitation_coef_end=end, imitation_frames=1000, **FAST[cls])
    weights = []
    for frames in (0, 250, 1000, 5000):
        model.num_timesteps = frames
        weights.append(model.imitation_weight())
    assert weights == pytest.approx(expected)


@pytest.mark.parametrize("cls", [MAPPO, MADDPG])
def test_loss_is_the_weighted_mean_squared_distance_to_the_teacher(cls):
    model = cls(small_env(), "ugv", teacher=constant_teacher(), verbose=0, imitation_coef=2.0,
                imitation_frames=1000, **FAST[cls])
    model.num_timesteps = 500  # weight 1.0
    observation = torch.zeros(3, 2, model.spec.observation_dim)
    action = torch.tensor([[0.6, -0.3], [0.0, 0.0]]).expand(3, 2, 2)
    acted = TensorDict({"ugv": TensorDict({"observation": observation, "action": action}, batch_size=[3, 2])}, [3])
    # Agent 0 matches the teacher; agent 1 is 0.6^2 + 0.3^2 = 0.45 away; mean over 6 = 0.225.
    assert float(model.imitation(acted, model.imitation_weight())["loss_imitation"]) == pytest.approx(0.225)
    model.num_timesteps = 1000
    assert model.imitation_weight() == 0.0 and "loss_imitation" not in model.imitation(acted, 0.0).keys()
    assert list(model.imitation.parameters()) == []  # the teacher's are not the learner's


@pytest.mark.parametrize("cls", [MAPPO, MADDPG])
def test_imitation_pulls_the_policy_to_the_teacher_and_stops_after_its_frames(cls):
    env = small_env()
    model = cls(env, "ugv", teacher=constant_teacher(), seed=0, verbose=0, imitation_coef=10.0,
                imitation_frames=20_000, **FAST[cls])
    observations = np.asarray(small_env(seed=5).reset()["ugv", "observation"])

    def distance():
        return float(np.linalg.norm(model.predict(observations) - np.array(TEACHER_ACTION), axis=-1).mean())

    before = distance()
    model.learn(4096)
    assert "loss_imitation" in model.last_losses
    assert before > 0.3 and distance() < 0.5 * before
    model.learn(20_000)
    assert "loss_imitation" not in model.last_losses  # the weight reached zero: the RL loss alone


def test_scripted_teacher_trains_both_algorithms():
    env = small_env()
    for cls in (MAPPO, MADDPG):
        model = cls(env, "ugv", teacher=ScriptedPolicy(env, "ugv"), verbose=0, imitation_coef=1.0, **FAST[cls])
        model.learn(256)
        assert np.isfinite(model.last_losses["loss_imitation"])


@pytest.mark.parametrize("cls", [MAPPO, MADDPG])
def test_loaded_model_keeps_the_schedule_and_takes_a_teacher(cls, tmp_path):
    env = small_env()
    model = cls(env, "ugv", teacher=constant_teacher(), verbose=0, imitation_coef=1.0, imitation_frames=1000,
                **FAST[cls])
    model.learn(256)
    path = model.save(tmp_path / "model.pt")
    with pytest.raises(ValueError, match="needs a teacher"):
        cls.load(path, env=env).learn(128)
    loaded = cls.load(path, env=env, teacher=constant_teacher())
    assert loaded.imitation_weight() == pytest.approx(model.imitation_weight()) and 0 < loaded.imitation_weight() < 1
    loaded.learn(128)


@pytest.mark.parametrize("cls", [MAPPO, MADDPG])
def test_bad_imitation_settings(cls):
    env = small_env()
    with pytest.raises(ValueError, match="needs a teacher"):
        cls(env, "ugv", verbose=0, imitation_coef=1.0, **FAST[cls]).learn(128)
    with pytest.raises(ValueError, match="the teacher must write"):
        cls(env, "ugv", verbose=0, teacher=constant_teacher(key=("ugv", "param")), **FAST[cls])
    with pytest.raises(ValueError, match="imitation_coef"):
        cls(env, "ugv", verbose=0, imitation_coef=-1.0, **FAST[cls])
    with pytest.raises(ValueError, match="imitation_coef_end"):
        cls(env, "ugv", verbose=0, imitation_coef=0.5, imitation_coef_end=1.0, **FAST[cls])
    with pytest.raises(ValueError, match="imitation_frames"):
        cls(env, "ugv", verbose=0, imitation_frames=0, **FAST[cls])


def test_recurrent_mappo_refuses_imitation():
    with pytest.raises(ValueError, match="recurrent"):
        MAPPO(small_env(), "ugv", verbose=0, recurrent=True, imitation_coef=1.0, teacher=constant_teacher())
