"""Exact resume: a stop counts only trained frames, and "learn N, save, load into a fresh env of
the same config, learn M" equals "learn N, learn M" in one process, bit for bit."""

import pytest
import torch

from meancrft_rl.algos import MADDPG, MAPPO, LambdaCallback
from meancrft_rl.algos.checkpoint import env_random_state
from meancrft_rl.envs import UAVEnv, UGVEnv

from conftest import assert_same

torch.set_num_threads(1)
MAPPO_TINY = dict(frames_per_batch=128, minibatch_size=64, epochs=2, hidden=(16,))
MAPPO_GRU = dict(MAPPO_TINY, recurrent=True, sequence_length=4)
MADDPG_TINY = dict(frames_per_batch=64, batch_size=32, buffer_size=160, warmup_frames=64, gradient_steps=2,
                   hidden=(16,), annealing_frames=512)
MADDPG_OU = dict(MADDPG_TINY, noise="ou", warmup_actions="policy")
CASES = [(MAPPO, MAPPO_TINY), (MAPPO, MAPPO_GRU), (MADDPG, MADDPG_TINY), (MADDPG, MADDPG_OU)]
IDS = ["mappo", "mappo-gru", "maddpg", "maddpg-ou"]


def ugv_env(seed=0):
    return UGVEnv(num_envs=8, n_ugvs=2, n_targets=2, n_obstacles=1, max_steps=12, seed=seed)


def state_of(model) -> dict:
    """Everything training reads, as comparable tensors and numbers."""
    state = {"parameters": model.get_parameters(), "timesteps": model.num_timesteps, "updates": model.num_updates,
             "rng": model._rng_state, "env": env_random_state(model.env)}
    if isinstance(model, MADDPG):
        state["buffer"] = model.replay_buffer.state_dict()
        state["noise"] = (model.noise_frames, model.sigma)
    return state


@pytest.mark.parametrize("cls, hyper", CASES, ids=IDS)
def test_save_load_learn_equals_learning_on(tmp_path, cls, hyper):
    straight = cls(ugv_env(), "ugv", seed=4, verbose=0, **hyper).learn(256)
    straight.save(tmp_path / "model.pt")
    if cls is MADDPG:
        straight.save_replay_buffer(tmp_path / "buffer.pt")

    resumed = cls.load(tmp_path / "model.pt", env=ugv_env(), verbose=0)  # a fresh env of the same config
    if cls is MADDPG:
        resumed.load_replay_buffer(tmp_path / "buffer.pt")
    assert_same(state_of(straight), state_of(resumed))

    torch.manual_seed(99)  # neither depends on torch's global generator
    straight.learn(192)
    torch.manual_seed(7)
    resumed.learn(192)
    assert straight.num_timesteps == 448 + (64 if cls is MAPPO else 0)  # whole batches
    assert_same(state_of(straight), state_of(resumed))


def test_the_environment_random_state_is_part_of_the_checkpoint(tmp_path):
    model = MAPPO(ugv_env(), "ugv", seed=1, verbose=0, **MAPPO_TINY).learn(128)
    model.save(tmp_path / "m.pt")
    fresh = ugv_env(seed=123)  # another seed: the checkpoint's state replaces it
    MAPPO.load(tmp_path / "m.pt", env=fresh)
    assert fresh.random_state() == model.env.random_state()
    assert fresh.random_state() != ugv_env(seed=123).random_state()


def test_a_uav_model_resumes_exactly_too(tmp_path):
    def env():
        return UAVEnv(num_envs=4, n_ugvs=1, n_uavs=2, n_targets=2, n_obstacles=1, max_steps=12, seed=3)

    straight = MADDPG(env(), "uav", seed=0, verbose=0, **MADDPG_TINY).learn(128)
    straight.save(tmp_path / "m.pt")
    straight.save_replay_buffer(tmp_path / "b.pt")
    resumed = MADDPG.load(tmp_path / "m.pt", env=env(), verbose=0)
    resumed.load_replay_buffer(tmp_path / "b.pt")
    for m in (straight, resumed):
        m.learn(128)
    assert_same(state_of(straight), state_of(resumed))


# ------------------------------------------------------------------------------ stopping
@pytest.mark.parametrize("hook", ["on_batch", "on_update"])
def test_a_stop_counts_only_the_frames_trained_on(hook):
    model = MAPPO(ugv_env(), "ugv", verbose=0, **MAPPO_TINY)
    batches = []

    def stop_at_second_batch(m, batch):
        batches.append(m.num_timesteps)
        return len(batches) < 2

    callback = (LambdaCallback(on_batch=stop_at_second_batch) if hook == "on_batch"
                else LambdaCallback(on_update=lambda m, losses: m.num_updates < 3))
    model.learn(10_000, callback=callback)
    if hook == "on_batch":  # the second batch is dropped before any update on it
        assert model.num_timesteps == 128 and model.num_updates == 2 * 2
    else:  # stopped within the first batch, which was partly trained on: it counts
        assert model.num_timesteps == 128 and model.num_updates == 3


def test_a_stopped_maddpg_batch_neither_fills_the_buffer_nor_anneals_the_noise():
    model = MADDPG(ugv_env(), "ugv", verbose=0, **MADDPG_TINY)
    model.learn(10_000, callback=LambdaCallback(on_batch=lambda m, batch: m.num_timesteps <= 128))
    assert model.num_timesteps == model.noise_frames == len(model.replay_buffer) == 128
    expected = MADDPG(ugv_env(), "ugv", verbose=0, **MADDPG_TINY).learn(128)
    assert model.sigma == expected.sigma


@pytest.mark.parametrize("cls, hyper", [(MAPPO, MAPPO_TINY), (MADDPG, MADDPG_TINY)], ids=["mappo", "maddpg"])
def test_an_asynchronous_run_resumes_exactly_too(tmp_path, cls, hyper):
    # The second learn call's worker copies the (restored) env and seeds it from the frames counted.
    straight = cls(ugv_env(), "ugv", seed=4, verbose=0, async_collection=True, **hyper).learn(256)
    straight.save(tmp_path / "model.pt")
    if cls is MADDPG:
        straight.save_replay_buffer(tmp_path / "buffer.pt")
    resumed = cls.load(tmp_path / "model.pt", env=ugv_env(), verbose=0, async_collection=True)
    if cls is MADDPG:
        resumed.load_replay_buffer(tmp_path / "buffer.pt")
    straight.learn(128)
    resumed.learn(128)
    assert_same(state_of(straight), state_of(resumed))
