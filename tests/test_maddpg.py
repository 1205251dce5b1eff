"""MADDPG: learning smoke test, determinism, save/load (exact resume), predict, config errors,
exploration noise, PettingZoo and other_policies."""

import dataclasses
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from meancrft_rl.algos.callbacks import LambdaCallback
from meancrft_rl.algos.evaluation import evaluate_policy
from meancrft_rl.algos.maddpg import MADDPG, MADDPGConfig
from meancrft_rl.algos.maddpg_networks import PerAgentCritic
from meancrft_rl.envs import UGVEnv
from meancrft_rl.envs.pettingzoo import ugv_parallel_env

from conftest import assert_same
from maddpg_cases import TINY, flat_params, model, small_env

torch.set_num_threads(1)


# ---------------------------------------------------------------------------- learning
def test_learns_single_ugv_navigation():
    """A few seconds of training take success from ~0.02 to ~0.9 (seeds 0-7 gave 0.88-0.97;
    returns from about -60 to about 0)."""
    make = lambda seed, n: UGVEnv(num_envs=n, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=50, seed=seed)
    m = MADDPG(make(0, 64), "ugv", seed=0, verbose=0, actor_lr=1e-3, critic_lr=1e-3, batch_size=256, buffer_size=50_000,
               frames_per_batch=256, gradient_steps=4, warmup_frames=1024, sigma_init=0.5, sigma_end=0.1,
               annealing_frames=16_384)
    eval_env = make(1000, 128)
    before = evaluate_policy(m, eval_env, 128)
    m.learn(16_384)
    after = evaluate_policy(m, eval_env, 128)
    assert m.num_updates == 4 * ((16_384 - 1024) // 256 + 1)  # from the batch that completes the warm-up
    assert after["success_rate"] >= before["success_rate"] + 0.5, (before, after)
    assert after["ugv"]["mean_reward"] >= before["ugv"]["mean_reward"] + 25, (before, after)


# ------------------------------------------------------------------------- determinism
def test_same_seed_same_parameters_different_seed_differs():
    a, b, c = model(seed=3), model(seed=3), model(seed=4, env=small_env(seed=4))
    for m in (a, b, c):
        m.learn(320)
    assert a.num_updates == b.num_updates == 10  # 5 batches of 64 frames, 2 updates each
    assert torch.equal(flat_params(a), flat_params(b))
    assert_same(a.get_parameters(), b.get_parameters())
    assert not torch.equal(flat_params(a), flat_params(c))


# ---------------------------------------------------------------------------- save/load
def test_save_load_round_trip_and_exact_resume(tmp_path):
    m = model(seed=1)
    m.learn(256)
    m.save(tmp_path / "model.pt")
    m.save_replay_buffer(tmp_path / "buffer.pt")
    loaded = MADDPG.load(tmp_path / "model.pt", env=small_env(seed=99))
    loaded.load_replay_buffer(tmp_path / "buffer.pt")

    obs = np.random.default_rng(0).uniform(-1, 1, (5, 2, m.spec.observation_dim)).astype(np.float32)
    np.testing.assert_allclose(m.predict(obs), loaded.predict(obs), atol=1e-6)
    assert_same(m.get_parameters(), loaded.get_parameters())  # actor, critic, both targets, both optimizers
    assert loaded.num_timesteps == m.num_timesteps and loaded.num_updates == m.num_updates
    assert loaded.noise_frames == m.noise_frames and loaded.sigma == pytest.approx(m.sigma)
    assert len(loaded.replay_buffer) == len(m.replay_buffer)
    assert_same(loaded.replay_buffer.transitions().to_dict(), m.replay_buffer.transitions().to_dict())
    # targets differ from the online networks after training, and are restored exactly
    target = m.get_parameters()["module/target_critic"]
    online = m.critic.state_dict()
    assert any(not torch.equal(target[k], online[k]) for k in online)

    torch.manual_seed(123)  # the global generator does not matter: each model has its own stream, saved
    for x in (m, loaded):  # same env state for both, then continue
        x.env.set_seed(7)
        x.learn(192)
    assert m.num_updates == loaded.num_updates
    assert_same(m.get_parameters(), loaded.get_parameters())


def test_loaded_without_env_predicts_and_refuses_to_learn(tmp_path):
    m = model()
    path = m.save(tmp_path / "m.pt")
    loaded = MADDPG.load(path)
    obs = np.zeros((2, m.spec.observation_dim), np.float32)
    np.testing.assert_allclose(loaded.predict(obs), m.predict(obs), atol=1e-6)
    with pytest.raises(ValueError, match="without an environment"):
        loaded.learn(64)


@pytest.mark.parametrize("kwargs, field", [(dict(n_ugvs=3), "n_agents"), (dict(n_obstacles=2), "observation_dim")])
def test_load_into_env_with_other_specs_names_the_field(tmp_path, kwargs, field):
    path = model().save(tmp_path / "m.pt")
    with pytest.raises(ValueError, match=field):
        MADDPG.load(path, env=small_env(**kwargs))


def test_replay_buffer_file_checks(tmp_path):
    m = model()
    m.learn(128)
    path = m.save_replay_buffer(tmp_path / "rb.pt")
    other = model(env=small_env(n_ugvs=3))
    with pytest.raises(ValueError, match="other specs"):
        other.load_replay_buffer(path)
    with pytest.raises(ValueError, match="recorded with buffer_size=2000, this model has buffer_size=100"):
        model(buffer_size=100).load_replay_buffer(path)
    (tmp_path / "junk.pt").write_bytes(b"not a buffer")
    with pytest.raises(ValueError, match="cannot read"):
        m.load_replay_buffer(tmp_path / "junk.pt")


def test_replay_buffer_wraps_and_round_trips(tmp_path):
    m = model(buffer_size=100, batch_size=32, frames_per_batch=48, warmup_frames=10**6)
    m.learn(48 * 3)  # 144 transitions into 100 slots: wrapped, cursor at 44
    assert len(m.replay_buffer) == 100 and m.replay_buffer.state_dict()["cursor"] == 44
    m.save_replay_buffer(tmp_path / "rb.pt")
    fresh = model(buffer_size=100, batch_size=32, frames_per_batch=48)
    fresh.load_replay_buffer(tmp_path / "rb.pt")
    assert fresh.replay_buffer.state_dict()["cursor"] == 44
    assert_same(fresh.replay_buffer.transitions().to_dict(), m.replay_buffer.transitions().to_dict())


def test_a_replay_buffer_file_of_format_2_still_loads(tmp_path):
    """Format 2 held one buffer (spec and state at the top); format 3 a list, one per layout."""
    m = model(frames_per_batch=48, warmup_frames=10**6)
    m.learn(96)
    torch.save({"format_version": 2, "group": m.group, "spec": dataclasses.asdict(m.spec), "num_timesteps": 96,
                "state": m.replay_buffer.state_dict()}, tmp_path / "v2.pt")
    fresh = model(frames_per_batch=48)
    fresh.load_replay_buffer(tmp_path / "v2.pt")
    assert len(fresh.replay_buffer) == 96
    assert_same(fresh.replay_buffer.transitions().to_dict(), m.replay_buffer.transitions().to_dict())


def test_memmap_storage_and_transition_size(tmp_path):
    m = model(storage="memmap", memmap_dir=str(tmp_path / "rb"))
    predicted = m.replay_buffer_nbytes()
    m.learn(128)
    assert len(m.replay_buffer) == 128 and m.num_updates > 0
    assert m.replay_buffer.nbytes() == predicted  # formula == what the storages allocated
    n, d = m.spec.n_agents, m.spec.observation_dim
    cells = 2000 + 2000 // 8 + 64 + 16  # one per transition, spare ones for episode ends and batch seams
    per_transition = 4 * n * (2 + 1) + 2 * n + 16  # action, reward, done, terminated, two cell numbers
    assert predicted == 2000 * per_transition + cells * 4 * n * d + 16 * (4 * n * d + 8)
    plain = 4 * (2 * n * d + 2 * n + n) + 2 * n + 8  # a TensorDictReplayBuffer: observation stored twice
    assert 0.5 * plain < m.transition_nbytes() < 0.65 * plain
    assert {p.parent.name for p in (tmp_path / "rb").rglob("*.memmap")} == {"transitions", "observations"}
    half = model(replay_observation_dtype="float16")
    assert half.replay_buffer_nbytes() == predicted - cells * 2 * n * d


# ----------------------------------------------------------------------------- predict
def test_predict_shapes_and_errors():
    env = small_env()
    m = model(env)
    d = m.spec.observation_dim
    single = m.predict(np.zeros((2, d), np.float32))
    batched = m.predict(np.zeros((5, 2, d), np.float32))
    assert single.shape == (2, 2) and batched.shape == (5, 2, 2)
    assert np.all(np.abs(batched) <= 1.0)
    td = m.predict(env.reset())
    assert td["ugv", "action"].shape == (16, 2, 2)
    noisy = m.predict(np.zeros((5, 2, d), np.float32), deterministic=False)
    assert noisy.shape == (5, 2, 2) and not np.allclose(noisy, batched)
    for bad in (np.zeros((3, d)), np.zeros((2, d + 1)), np.zeros(d), np.zeros((1, 1, 2, d))):
        with pytest.raises(ValueError, match="shape"):
            m.predict(bad)
    with pytest.raises(ValueError, match="NaN"):
        m.predict(np.full((2, d), np.nan))


# -------------------------------------------------------------------- hyperparameters
@pytest.mark.parametrize("kwargs, match", [
    (dict(actor_lr=-0.1), "actor_lr"),
    (dict(critic_lr=0.0), "critic_lr"),
    (dict(tau=0.0), "tau"),
    (dict(tau=1.5), "tau"),
    (dict(gamma=1.01), "gamma"),
    (dict(batch_size=4096, buffer_size=1000), "batch_size"),
    (dict(frames_per_batch=0), "frames_per_batch"),
    (dict(gradient_steps=0), "gradient_steps"),
    (dict(warmup_frames=-1), "warmup_frames"),
    (dict(noise="pink"), "noise"),
    (dict(sigma_end=0.9, sigma_init=0.5), "sigma_end"),
    (dict(hidden=()), "hidden"),
    (dict(storage="disk"), "storage"),
    (dict(policy_gradient="mine"), "policy_gradient"),
    (dict(actor_param_penalty=-1e-3), "actor_param_penalty"),
    (dict(critic="per_head"), "critic"),
    (dict(actor_lr=float("nan")), "actor_lr"),
    (dict(batch_size=32.0), "batch_size"),
    (dict(lerning_rate=0.1), "unknown hyperparameter"),
])
def test_bad_hyperparameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MADDPG(small_env(num_envs=2), "ugv", verbose=0, **kwargs)


def test_defaults_learn_and_paper_gives_the_papers_values():
    c = MADDPGConfig().validate()
    assert (c.actor_lr, c.critic_lr, c.gamma, c.tau, c.batch_size, c.buffer_size, c.hidden, c.critic,
            c.actor_param_penalty) == (1e-3, 1e-3, 0.99, 0.01, 1024, 1_000_000, (128, 128), "agent_centric", 1e-3)
    p = MADDPGConfig.paper().validate()
    assert (p.actor_lr, p.critic_lr, p.gamma, p.tau, p.batch_size, p.buffer_size, p.hidden, p.critic,
            p.actor_param_penalty) == (0.01, 0.01, 0.99, 0.01, 1024, 1_000_000, (64, 64), "per_agent", 1e-3)
    changed = {"actor_lr", "critic_lr", "hidden", "critic"}
    assert {f: getattr(p, f) for f in c.__dataclass_fields__ if f not in changed} == \
        {f: getattr(c, f) for f in c.__dataclass_fields__ if f not in changed}  # the rest: the defaults
    assert MADDPGConfig.paper(batch_size=64, hidden=[8]) == dataclasses.replace(p, batch_size=64, hidden=(8,))
    assert type(MADDPG(small_env(num_envs=2), "ugv", verbose=0, **dataclasses.asdict(p)).critic.module) is PerAgentCritic


# ------------------------------------------------------------------------------- noise
def _noise_autocorrelation(m, frames=320):
    """Lag-1 autocorrelation over time of (collected action - deterministic action)."""
    batches = []
    m.learn(frames, callback=LambdaCallback(on_batch=lambda model, batch: batches.append(batch.clone())))
    batch = torch.cat(batches, dim=1)  # [envs, T]
    with torch.no_grad():
        noise = batch["ugv", "action"] - m.actor(batch.clone())["ugv", "action"]
    x = noise[:, :-1].flatten()
    y = noise[:, 1:].flatten()
    return float(torch.corrcoef(torch.stack([x, y]))[0, 1])


def test_gaussian_noise_anneals():
    m = model(sigma_init=0.5, sigma_end=0.1, annealing_frames=1000, warmup_frames=0)
    assert m.sigma == pytest.approx(0.5)
    m.learn(256)
    assert m.sigma == pytest.approx(0.5 - 0.4 * 256 / 1000, abs=1e-6)
    assert float(m.noise.sigma) == pytest.approx(m.sigma)
    m.learn(1024)
    assert m.sigma == pytest.approx(0.1)
    # white noise: consecutive steps uncorrelated (policy fixed: no updates)
    white = model(small_env(max_steps=80), sigma_init=0.3, sigma_end=0.3, warmup_frames=10**6, warmup_actions="policy")
    assert abs(_noise_autocorrelation(white)) < 0.2


def test_ou_noise_runs_and_is_correlated():
    m = model(small_env(max_steps=80), noise="ou", sigma_init=0.3, sigma_end=0.3, warmup_frames=10**6, warmup_actions="policy")
    assert _noise_autocorrelation(m) > 0.6  # theta=0.15: about 0.85 per step
    m = model(noise="ou", sigma_init=0.5, sigma_end=0.1, annealing_frames=1000)
    m.learn(256)
    assert m.num_updates > 0 and math.isfinite(m.last_losses["loss_value"])
    assert m.sigma == pytest.approx(0.5 - 0.4 * 256 / 1000, abs=1e-6)


def test_warmup_actions_are_uniform_random():
    batches = []
    m = model(warmup_frames=192, frames_per_batch=64)
    m.learn(128, callback=LambdaCallback(on_batch=lambda model, batch: batches.append(batch.clone())))
    assert m.num_updates == 0  # no update before warmup_frames
    actions = torch.cat([b["ugv", "action"].flatten() for b in batches])
    assert actions.abs().max() <= 1.0 and actions.std() > 0.5  # uniform in [-1, 1]: std 0.58
    m.learn(64)  # this batch completes the warm-up: its frames are random too, then updates start
    assert m.num_updates == TINY["gradient_steps"]


# -------------------------------------------------------------- other envs and groups
def test_trains_on_pettingzoo_adapter():
    m = MADDPG(ugv_parallel_env(n_ugvs=2, n_targets=1, n_obstacles=1, max_steps=15), "ugv", seed=0, verbose=0,
               **{**TINY, "frames_per_batch": 32, "batch_size": 32, "warmup_frames": 32})
    m.learn(128)
    assert m.num_updates > 0 and math.isfinite(m.last_losses["loss_value"])
    assert m.predict(np.zeros((2, m.spec.observation_dim), np.float32)).shape == (2, 2)
    assert len(m.replay_buffer) == 128


def test_team_shared_signals_are_expanded_over_the_group():
    """Envs with done/terminated (or a shared reward) only at the root still give the loss
    group-level entries shaped [envs, steps, n_agents, 1]."""
    from meancrft_rl.algos.groups import with_group_signals

    env = small_env(num_envs=4)
    batch = env.rollout(5, break_when_any_done=False)  # [4, 5]
    full = model(env)._transitions(batch)
    assert full.batch_size == (4, 5) and full["next", "ugv", "done"].shape == (4, 5, 2, 1)
    stripped = with_group_signals(batch.exclude(("next", "ugv", "done"), ("next", "ugv", "terminated")), "ugv")
    for key in (("next", "ugv", "done"), ("next", "ugv", "terminated")):
        assert torch.equal(stripped[key], full[key])
    shared = batch.exclude(("next", "ugv", "reward"))
    shared.set(("next", "reward"), batch["next", "ugv", "reward"].mean(-2))
    assert with_group_signals(shared, "ugv")["next", "ugv", "reward"].shape == (4, 5, 2, 1)
    with pytest.raises(ValueError, match="reward"):
        with_group_signals(batch.exclude(("next", "ugv", "reward")), "ugv")


class TwoGroupEnv(EnvBase):
    """Toy env: group "a" (2 agents) and group "b" (1 agent); every agent is rewarded for
    steering its action towards its observation; episodes of 10 steps."""

    batch_locked = True

    def __init__(self, num_envs=8):
        super().__init__(batch_size=torch.Size([num_envs]))
        B = num_envs
        self.sizes = {"a": 2, "b": 1}
        self.full_observation_spec = Composite(
            {g: Composite(observation=Unbounded(shape=(B, n, 2)), shape=(B, n)) for g, n in self.sizes.items()}, shape=(B,))
        self.full_action_spec = Composite(
            {g: Composite(action=Bounded(-1.0, 1.0, shape=(B, n, 2)), shape=(B, n)) for g, n in self.sizes.items()}, shape=(B,))
        self.full_reward_spec = Composite(
            {g: Composite(reward=Unbounded(shape=(B, n, 1)), shape=(B, n)) for g, n in self.sizes.items()}, shape=(B,))
        done = {k: Bounded(0, 1, shape=(B, 1), dtype=torch.bool) for k in ("done", "terminated", "truncated")}
        for g, n in self.sizes.items():
            done[g] = Composite({k: Bounded(0, 1, shape=(B, n, 1), dtype=torch.bool)
                                 for k in ("done", "terminated", "truncated")}, shape=(B, n))
        self.full_done_spec = Composite(done, shape=(B,))
        self.rng = torch.Generator().manual_seed(0)
        self.t = torch.zeros(B, dtype=torch.long)
        self.obs = {g: torch.zeros(B, n, 2) for g, n in self.sizes.items()}

    def _out(self, reward=None):
        B = self.batch_size[0]
        trunc = (self.t >= 10).unsqueeze(-1)
        out = {"done": trunc, "terminated": torch.zeros_like(trunc), "truncated": trunc}
        for g, n in self.sizes.items():
            entry = {"observation": self.obs[g].clone(), "done": trunc.unsqueeze(1).expand(B, n, 1),
                     "terminated": torch.zeros(B, n, 1, dtype=torch.bool), "truncated": trunc.unsqueeze(1).expand(B, n, 1)}
            if reward is not None:
                entry["reward"] = reward[g]
            out[g] = TensorDict(entry, batch_size=(B, n))
        return TensorDict(out, batch_size=(B,))

    def _reset(self, tensordict=None, **kwargs):
        rows = torch.ones(self.batch_size[0], dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            rows = tensordict["_reset"].reshape(-1)
        self.t[rows] = 0
        for g in self.sizes:
            self.obs[g][rows] = torch.rand(self.obs[g][rows].shape, generator=self.rng) * 2 - 1
        return self._out()

    def _step(self, tensordict):
        reward = {g: -(tensordict[g, "action"] - self.obs[g]).abs().sum(-1, keepdim=True) for g in self.sizes}
        self.t += 1
        for g in self.sizes:
            self.obs[g] = torch.rand(self.obs[g].shape, generator=self.rng) * 2 - 1
        return self._out(reward)

    def _set_seed(self, seed):
        self.rng = torch.Generator().manual_seed(int(seed or 0))


def test_other_policies_act_for_the_other_group():
    env = TwoGroupEnv()
    with pytest.raises(ValueError, match="other_policies"):
        MADDPG(env, "a", verbose=0, **TINY)
    zeros = TensorDictModule(torch.zeros_like, in_keys=[("a", "observation")], out_keys=[("a", "action")])
    frozen = MADDPG(env, "b", other_policies={"a": zeros}, seed=5, verbose=0, **TINY)
    frozen_state = {k: v.clone() for k, v in frozen.actor.state_dict().items()}
    batches = []
    m = MADDPG(env, "a", other_policies={"b": frozen}, seed=0, verbose=0, **TINY)
    m.learn(192, callback=LambdaCallback(on_batch=lambda model, batch: batches.append(batch.clone())))
    assert m.num_updates > 0
    assert_same(frozen.actor.state_dict(), frozen_state)  # not trained
    b = batches[-1]
    with torch.no_grad():
        expected = frozen.actor(b.select(("b", "observation")).clone())["b", "action"]
    torch.testing.assert_close(b["b", "action"], expected)  # deterministic: no noise for the other group
    ev = evaluate_policy(m, TwoGroupEnv(), 8)
    assert set(ev) >= {"a", "b"}
