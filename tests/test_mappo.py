"""MAPPO: learning, determinism, save/load, predict, hyperparameter errors, spec checks,
other groups' policies and PettingZoo envs."""

import dataclasses

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from tensordict import TensorDict  # noqa: E402
from tensordict.nn import TensorDictModule  # noqa: E402
from torchrl.data import Bounded, Categorical, Composite, Unbounded  # noqa: E402
from torchrl.envs import EnvBase  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from meancrft_rl.algos.callbacks import LambdaCallback  # noqa: E402
from meancrft_rl.algos.evaluation import evaluate_policy  # noqa: E402
from meancrft_rl.algos.mappo import MAPPO, MAPPOConfig  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402
from meancrft_rl.envs.pettingzoo import ugv_parallel_env  # noqa: E402

# Small and fast: 16 envs x 8 steps per batch, 2 minibatches, 2 epochs -> 4 updates per batch.
TINY = dict(frames_per_batch=128, minibatch_size=64, epochs=2)


def tiny_env(seed=0, **kwargs):
    kw = dict(num_envs=16, n_ugvs=2, n_targets=1, n_obstacles=1, n_terrain=0, max_steps=20, seed=seed)
    kw.update(kwargs)
    return UGVEnv(**kw)


def parameters(model):
    return {f"{name}.{k}": v.detach().clone() for name, m in model._modules().items() for k, v in m.state_dict().items()}


def assert_same_state(a, b):
    assert a.keys() == b.keys()
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, msg=k)


# ---------------------------------------------------------------------------------- learning
def test_learns_ugv_navigation_quickly():
    """20k frames (~2-3 s) take one UGV from standing still (its deterministic action is ~0 at
    init) to reaching its target in fresh episodes. Seen with seeds 0-5 (model, env and eval env
    seeds varied together): success 0.00 -> 1.00, return -52..-56 -> +3.6..+4.5."""
    env = UGVEnv(num_envs=64, n_ugvs=1, n_targets=1, n_obstacles=0, n_terrain=0, max_steps=50, seed=0)
    eval_env = UGVEnv(num_envs=128, n_ugvs=1, n_targets=1, n_obstacles=0, n_terrain=0, max_steps=50, seed=4321)
    model = MAPPO(env, seed=0, verbose=0, frames_per_batch=2048, minibatch_size=512, epochs=4, lr=1e-3)
    before = evaluate_policy(model, eval_env, 128)
    model.learn(20_000)
    after = evaluate_policy(model, eval_env, 128)
    assert model.num_timesteps == 20_480 and model.num_updates == 10 * 4 * 4
    assert after["ugv"]["mean_reward"] > before["ugv"]["mean_reward"] + 30, (before, after)
    assert after["success_rate"] >= 0.7 and before["success_rate"] <= 0.2, (before, after)


# ------------------------------------------------------------------------------- determinism
def test_same_seed_same_parameters_other_seed_differs():
    def trained(seed):
        model = MAPPO(tiny_env(), seed=seed, verbose=0, **TINY)
        return parameters(model.learn(256)), model

    a, model = trained(0)
    b, _ = trained(0)
    c, _ = trained(1)
    assert model.num_updates == 8
    assert_same_state(a, b)
    assert any(not torch.equal(a[k], c[k]) for k in a if "value_norm" not in k)
    # and the updates did change the networks
    fresh = parameters(MAPPO(tiny_env(), seed=0, verbose=0, **TINY))
    assert any(not torch.equal(a[k], fresh[k]) for k in a)


# ---------------------------------------------------------------------------- save and load
def test_save_load_round_trip_and_resume(tmp_path):
    model = MAPPO(tiny_env(), seed=3, verbose=0, **TINY).learn(256)
    path = model.save(tmp_path / "mappo.pt")

    loaded = MAPPO.load(path, env=tiny_env())
    assert loaded.config == model.config and loaded.num_timesteps == model.num_timesteps == 256
    assert loaded.num_updates == model.num_updates
    obs = np.random.default_rng(0).uniform(-1, 1, (7, 2, model.spec.observation_dim)).astype(np.float32)
    np.testing.assert_allclose(loaded.predict(obs), model.predict(obs), atol=1e-6)
    without_env = MAPPO.load(path)
    np.testing.assert_allclose(without_env.predict(obs[0]), model.predict(obs[0]), atol=1e-6)
    with pytest.raises(ValueError, match="without an environment"):
        without_env.learn(128)

    # optimizer state restored exactly
    sa, sb = model.optimizer.state_dict(), loaded.optimizer.state_dict()
    assert sa["param_groups"] == sb["param_groups"]
    assert sa["state"].keys() == sb["state"].keys()
    for i in sa["state"]:
        for k in sa["state"][i]:
            torch.testing.assert_close(sa["state"][i][k], sb["state"][i][k], rtol=0, atol=0)
    assert_same_state(parameters(model), parameters(loaded))

    # training resumes identically (same env seed and torch seed for both continuations)
    for m in (model, loaded):
        torch.manual_seed(11)
        m.env.set_seed(11)
        m.learn(256)
    assert_same_state(parameters(model), parameters(loaded))
    assert model.num_timesteps == loaded.num_timesteps == 512


def test_learning_rate_anneals_linearly_over_lr_frames_and_resumes_on_schedule(tmp_path):
    constant = MAPPO(tiny_env(), seed=3, verbose=0, **TINY).learn(256)
    assert constant.learning_rate() == constant.optimizer.param_groups[0]["lr"] == 1e-3
    model = MAPPO(tiny_env(), seed=3, verbose=0, lr=1e-3, lr_end=1e-4, lr_frames=256, **TINY).learn(128)
    # the updates of the first batch run at 128 of 256 frames: halfway from 1e-3 to 1e-4
    assert model.optimizer.param_groups[0]["lr"] == model.last_losses["learning_rate"] == pytest.approx(5.5e-4)
    loaded = MAPPO.load(model.save(tmp_path / "mappo.pt"), env=tiny_env())
    for m in (model, loaded):
        torch.manual_seed(11)
        m.env.set_seed(11)
        m.learn(256)
        assert m.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)  # 384 frames: past lr_frames
    assert_same_state(parameters(model), parameters(loaded))


def test_load_checks_the_environment_specs(tmp_path):
    path = MAPPO(tiny_env(), verbose=0, **TINY).save(tmp_path / "m.pt")
    with pytest.raises(ValueError, match="observation_dim"):
        MAPPO.load(path, env=tiny_env(n_obstacles=3))
    with pytest.raises(ValueError, match="n_agents"):
        MAPPO.load(path, env=tiny_env(n_ugvs=3, n_obstacles=0))


# ---------------------------------------------------------------------------------- predict
def test_predict_shapes_and_errors():
    env = tiny_env()
    model = MAPPO(env, verbose=0, **TINY)
    d = model.spec.observation_dim
    rng = np.random.default_rng(1)
    single = model.predict(rng.uniform(-1, 1, (2, d)))
    assert single.shape == (2, 2) and single.dtype == np.float32
    batch = model.predict(rng.uniform(-1, 1, (5, 2, d)))
    assert batch.shape == (5, 2, 2) and np.abs(batch).max() <= 1.0
    stochastic = model.predict(rng.uniform(-1, 1, (5, 2, d)), deterministic=False)
    assert stochastic.shape == (5, 2, 2) and np.abs(stochastic).max() <= 1.0

    td = model.predict(env.reset())
    assert isinstance(td, TensorDict) and td["ugv", "action"].shape == (16, 2, 2)
    for bad in (np.zeros((2, d + 1)), np.zeros((3, d)), np.zeros(d), np.zeros((1, 1, 2, d))):
        with pytest.raises(ValueError, match="shape"):
            model.predict(bad)
    with pytest.raises(ValueError, match="NaN"):
        model.predict(np.full((2, d), np.nan))


def test_deterministic_policy_ignores_the_exploration_mode():
    model = MAPPO(tiny_env(), verbose=0, **TINY).learn(128)
    td = tiny_env().reset()
    policy = model.deterministic_policy()
    with set_exploration_type(ExplorationType.RANDOM):
        a = policy(td.clone())["ugv", "action"]
        b = policy(td.clone())["ugv", "action"]
        c = model._exploration_policy()(td.clone())["ugv", "action"]
        d = model._exploration_policy()(td.clone())["ugv", "action"]
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert not torch.equal(c, d)
    loc = policy(td.clone())["ugv", "loc"]
    torch.testing.assert_close(a, torch.tanh(loc))


# ---------------------------------------------------------------------------- hyperparameters
@pytest.mark.parametrize("kwargs, field", [
    (dict(lr=-1e-3), "lr"),
    (dict(lr=0.0), "lr"),
    (dict(gamma=1.5), "gamma"),
    (dict(gamma=0.0), "gamma"),
    (dict(gae_lambda=-0.1), "gae_lambda"),
    (dict(epochs=0), "epochs"),
    (dict(epochs=2.5), "epochs"),
    (dict(frames_per_batch=128, minibatch_size=256), "minibatch_size"),
    (dict(clip_epsilon=0), "clip_epsilon"),
    (dict(max_grad_norm=-1), "max_grad_norm"),
    (dict(entropy_coeff=float("nan")), "entropy_coeff"),
    (dict(hidden=()), "hidden"),
    (dict(hidden=(64, 0)), "hidden"),
    (dict(activation="gelu"), "activation"),
    (dict(value_norm="batch"), "value_norm"),
    (dict(critic="mixer"), "critic"),
    (dict(share_params="yes"), "share_params"),
    (dict(recurrent=True, share_params=False), "share_params=True"),
    (dict(recurrent=True, sequence_length=0), "sequence_length"),
    (dict(recurrent=True, sequence_length=128, minibatch_size=64, frames_per_batch=128), "at least one sequence"),
    (dict(lr_end=2e-3), "lr_end"),
    (dict(lr_end=1e-4, lr_frames=0), "lr_frames"),
    (dict(learning_rate=1e-3), "unknown hyperparameter"),
])
def test_bad_hyperparameters(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MAPPO(tiny_env(num_envs=2), verbose=0, **kwargs)


def test_config_defaults_learn_and_paper_gives_the_papers_values():
    c = MAPPOConfig().validate()
    assert (c.lr, c.gamma, c.gae_lambda, c.clip_epsilon, c.epochs, c.max_grad_norm) == (1e-3, 0.99, 0.95, 0.2, 4, 10.0)
    assert c.hidden == (64, 64) and c.activation == "tanh" and c.policy_final_gain == 0.01
    assert c.share_params and c.value_norm == "popart" and c.normalize_advantage and not c.recurrent
    assert (c.frames_per_batch, c.minibatch_size, c.critic) == (8192, 2048, "shared")
    assert dataclasses.replace(c, hidden=[32]).hidden == (32,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.lr = 1.0
    p = MAPPOConfig.paper().validate()
    assert (p.lr, p.gamma, p.gae_lambda, p.epochs, p.max_grad_norm, p.activation, p.policy_final_gain) == \
        (7e-4, 0.99, 0.95, 10, 10.0, "tanh", 0.01)
    assert p.recurrent and p.sequence_length == 10 and p.hidden == (64, 64, 64)  # fc 64, fc 64, GRU 64
    assert p.frames_per_batch == p.minibatch_size == 7680 and (p.frames_per_batch // 256) % p.sequence_length == 0
    changed = {"lr", "epochs", "hidden", "recurrent", "sequence_length", "frames_per_batch", "minibatch_size"}
    assert {f: getattr(p, f) for f in c.__dataclass_fields__ if f not in changed} == \
        {f: getattr(c, f) for f in c.__dataclass_fields__ if f not in changed}  # the rest: the defaults
    assert MAPPOConfig.paper(epochs=2, hidden=[8, 8]) == dataclasses.replace(p, epochs=2, hidden=(8, 8))


def test_the_papers_config_builds_algorithm_4s_gru_networks_and_trains():
    from torchrl.modules import GRUModule

    config = MAPPOConfig.paper(frames_per_batch=160, minibatch_size=160, epochs=2)  # 16 envs x 10 steps
    model = MAPPO(tiny_env(), verbose=0, **dataclasses.asdict(config))
    for net, inputs in ((model.actor_module, model.spec.observation_dim),
                        (model.critic_net, model.spec.n_agents * model.spec.observation_dim)):
        linears = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
        assert [(m.in_features, m.out_features) for m in linears[:2]] == [(inputs, 64), (64, 64)]
        (gru,) = [m.gru for m in net.modules() if isinstance(m, GRUModule)]
        assert (gru.input_size, gru.hidden_size, gru.num_layers) == (64, 64, 1)
        assert len(linears) == 3  # and the head
    model.learn(320)
    assert model.num_updates == 2 * 2 and np.isfinite(model.last_losses["loss"])  # one minibatch per epoch


@pytest.mark.parametrize("kwargs", [
    dict(share_params=False, critic="per_agent", value_norm="running", clip_value=True, activation="relu",
         hidden=(32,), loss_critic_type="smooth_l1"),
    dict(value_norm="none", normalize_advantage=False),
])
def test_other_network_options_train(kwargs, tmp_path):
    model = MAPPO(tiny_env(), verbose=0, **TINY, **kwargs).learn(128)
    assert model.num_updates == 4 and np.isfinite(model.last_losses["loss"])
    loaded = MAPPO.load(model.save(tmp_path / "m.pt"), env=tiny_env())
    assert_same_state(parameters(model), parameters(loaded))


def test_policy_final_layer_gain_and_losses_reported():
    model = MAPPO(tiny_env(), verbose=0, **TINY)
    last = model.actor_module.module[0].params["4", "weight"]  # depth 2: Linear, Tanh, Linear, Tanh, Linear
    assert last.abs().max() < 0.05  # orthogonal with gain 0.01
    seen = []
    model.learn(128, callback=LambdaCallback(on_update=lambda m, losses: seen.append(losses)))
    assert len(seen) == 4
    for key in ("loss_objective", "loss_critic", "loss_entropy", "entropy", "grad_norm", "kl_approx", "clip_fraction"):
        assert all(isinstance(s[key], float) and np.isfinite(s[key]) for s in seen), key
    assert float(model.value_norm.debiasing_term) > 0  # value normalisation statistics are updated


# ------------------------------------------------------------------------------ other groups
class TwoGroupEnv(EnvBase):
    """Two groups ("ugv": 2 agents, "uav": 1 agent) that move toward the origin; per-group
    reward but done flags only at the root (the loss must fall back to them)."""

    batch_locked = True

    def __init__(self, num_envs=8, max_steps=10):
        super().__init__(batch_size=torch.Size([num_envs]))
        B, self.max_steps = num_envs, max_steps
        obs, act, rew = {}, {}, {}
        for g, n in (("ugv", 2), ("uav", 1)):
            obs[g] = Composite(observation=Unbounded(shape=(B, n, 4)), shape=(B, n))
            act[g] = Composite(action=Bounded(low=-1.0, high=1.0, shape=(B, n, 2)), shape=(B, n))
            rew[g] = Composite(reward=Unbounded(shape=(B, n, 1)), shape=(B, n))
        self.full_observation_spec = Composite(obs, shape=(B,))
        self.full_action_spec = Composite(act, shape=(B,))
        self.full_reward_spec = Composite(rew, shape=(B,))
        self.full_done_spec = Composite(
            {k: Categorical(2, shape=(B, 1), dtype=torch.bool) for k in ("done", "terminated", "truncated")}, shape=(B,))
        self._gen = torch.Generator().manual_seed(0)
        self.pos = {"ugv": torch.zeros(B, 2, 2), "uav": torch.zeros(B, 1, 2)}
        self.t = torch.zeros(B, dtype=torch.long)

    @property
    def group_map(self):
        return {"ugv": ["ugv_0", "ugv_1"], "uav": ["uav_0"]}

    def _obs(self):
        mean_other = {"ugv": self.pos["uav"].mean(1, keepdim=True), "uav": self.pos["ugv"].mean(1, keepdim=True)}
        return {g: TensorDict({"observation": torch.cat([p, mean_other[g].expand_as(p)], -1)}, batch_size=p.shape[:2])
                for g, p in self.pos.items()}

    def _reset(self, tensordict=None, **kwargs):
        B = self.batch_size[0]
        rows = torch.ones(B, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            rows = tensordict["_reset"].reshape(B)
        for g, p in self.pos.items():
            p[rows] = torch.rand(p[rows].shape, generator=self._gen) * 4 - 2
        self.t[rows] = 0
        false = torch.zeros(B, 1, dtype=torch.bool)
        return TensorDict({**self._obs(), "done": false, "terminated": false, "truncated": false.clone()}, batch_size=(B,))

    def _step(self, tensordict):
        B = self.batch_size[0]
        for g, p in self.pos.items():
            p += 0.3 * tensordict[g, "action"]
        self.t += 1
        truncated = (self.t >= self.max_steps).unsqueeze(-1)
        out = self._obs()
        for g, p in self.pos.items():
            out[g]["reward"] = -p.norm(dim=-1, keepdim=True)
        false = torch.zeros(B, 1, dtype=torch.bool)
        return TensorDict({**out, "done": truncated, "terminated": false, "truncated": truncated}, batch_size=(B,))

    def _set_seed(self, seed):
        self._gen.manual_seed(int(seed or 0))


def test_other_policies_act_for_the_other_group():
    env = TwoGroupEnv()
    with pytest.raises(ValueError, match="other_policies"):
        MAPPO(env, group="ugv", verbose=0, **TINY)
    still = TensorDictModule(lambda obs: torch.zeros(*obs.shape[:-1], 2), in_keys=[("uav", "observation")],
                             out_keys=[("uav", "action")])
    batches = []
    keep = LambdaCallback(on_batch=lambda m, batch: batches.append(batch.clone()))
    ugv = MAPPO(env, group="ugv", other_policies={"uav": still}, verbose=0, **TINY).learn(256, callback=keep)
    assert ugv.loss.tensor_keys.done == ("ugv", "done") and ugv.loss.tensor_keys.reward == ("ugv", "reward")
    done = batches[-1]["next", "ugv", "done"]  # the env's root done, expanded over the group's agents
    assert done.shape == (8, 16, 2, 1) and torch.equal(done, batches[-1]["next", "done"].unsqueeze(-2).expand_as(done))
    assert ugv.num_updates == 8 and np.isfinite(ugv.last_losses["loss"])
    assert batches[-1]["uav", "action"].shape == (8, 16, 1, 2)
    assert (batches[-1]["uav", "action"] == 0).all()  # the frozen module's actions
    assert batches[-1]["ugv", "action"].std() > 0.1  # sampled

    # the trained UGV model then acts, deterministically, while the UAV learns
    batches.clear()
    uav = MAPPO(env, group="uav", other_policies={"ugv": ugv}, verbose=0, **TINY).learn(128, callback=keep)
    b = batches[-1]
    expected = ugv.predict(b["ugv", "observation"].reshape(-1, 2, 4).numpy()).reshape(b["ugv", "action"].shape)
    np.testing.assert_allclose(b["ugv", "action"].numpy(), expected, atol=1e-6)
    assert uav.num_updates == 4
    with pytest.warns(UserWarning, match=r"reports no \('info', 'success'\) entry: success_rate is nan"):
        result = evaluate_policy(uav, TwoGroupEnv(num_envs=4), 4)
    assert set(result) >= {"ugv", "uav"} and np.isnan(result["success_rate"])


# ---------------------------------------------------------------------------------- pettingzoo
def test_trains_on_a_pettingzoo_parallel_env(tmp_path):
    model = MAPPO(ugv_parallel_env(n_ugvs=2, n_targets=1, n_obstacles=1, max_steps=20), verbose=0,
                  frames_per_batch=64, minibatch_size=32, epochs=2)
    assert model.group == "ugv" and model.spec.n_agents == 2
    model.learn(128)
    assert model.num_timesteps == 128 and model.num_updates == 8
    assert np.isfinite(model.last_losses["loss"]) and model.last_batch_stats["episodes"] >= 1
    obs = np.zeros((2, model.spec.observation_dim), np.float32)
    loaded = MAPPO.load(model.save(tmp_path / "pz.pt"), env=ugv_parallel_env(n_ugvs=2, n_targets=1, n_obstacles=1))
    np.testing.assert_allclose(loaded.predict(obs), model.predict(obs), atol=1e-6)


# -------------------------------------------------------------------------------- recurrent
RECURRENT = dict(TINY, recurrent=True, sequence_length=4, hidden=(16, 8))


def recurrent_batch(**kwargs):
    """One collected batch [16 envs, 8 steps] in which episodes of different lengths end and restart."""
    from meancrft_rl.algos.groups import with_group_signals

    model = MAPPO(tiny_env(max_steps=3, n_targets=[1, 2]), verbose=0, **dict(RECURRENT, **kwargs))
    collector = model._collector(frames_per_batch=128, total=128)
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.shape == (16, 8) and batch["is_init"][:, 1:].any() and not batch["is_init"].all()
    return model, with_group_signals(batch, model.group)


def test_recurrent_unroll_reproduces_what_collection_computed():
    """The training unroll (from the hidden state stored at each sequence's start, zeroed where an
    episode starts) gives exactly the policy outputs seen during collection, for whole batches
    and for chunks; episodes of different lengths end and restart inside the batch. The agents
    share the GRU but not their sequences: swapping two agents' inputs swaps their outputs."""
    from torchrl.modules import set_recurrent_mode

    model, batch = recurrent_batch()
    hidden = batch["ugv_actor_hidden"]
    assert hidden.shape == (16, 8, 2, 1, 8)  # [envs, T, agents, GRU layers, units]
    # Hidden states are carried: the input of step t+1 is the output of step t, unless an episode starts.
    carried = ~batch["is_init"][:, 1:, 0]
    torch.testing.assert_close(hidden[:, 1:][carried], batch["next", "ugv_actor_hidden"][:, :-1][carried])
    assert not torch.equal(hidden[:, 1:][carried], torch.zeros_like(hidden[:, 1:][carried]))
    chunks = batch.reshape(16, 2, 4).flatten(0, 1)
    inputs = ("is_init", "ugv_actor_hidden", ("ugv", "observation"))
    with torch.no_grad(), set_recurrent_mode(True):
        for data in (batch, chunks):
            replay = model.actor_module(data.select(*inputs).clone())
            torch.testing.assert_close(replay["ugv", "loc"], data["ugv", "loc"], rtol=0, atol=1e-6)
        swapped = chunks.select(*inputs).clone()
        for key in inputs[1:]:
            swapped.set(key, swapped.get(key).flip(2))
        swapped = model.actor_module(swapped)
        torch.testing.assert_close(swapped["ugv", "loc"], chunks["ugv", "loc"].flip(2), rtol=0, atol=1e-6)


@pytest.mark.parametrize("critic, value_norm", [("shared", "popart"), ("per_agent", "none")])
def test_recurrent_gae_values_each_step_as_the_collection_did(critic, value_norm):
    """GAE unrolls the critic over each env's steps: its values are those the critic computed
    step by step while collecting, and the values of the "next" observations are one more step
    from the hidden state after each step, also where the episode ended and the env reset."""
    model, batch = recurrent_batch(critic=critic, value_norm=value_norm)
    assert batch["next", "done"].any()
    collected = batch["ugv", "state_value"].clone()
    data = model._advantages(batch)
    torch.testing.assert_close(data["ugv", "state_value"], collected, rtol=0, atol=1e-6)
    one_step = TensorDict({("ugv", "observation"): batch["next", "ugv", "observation"],
                           "ugv_critic_hidden": batch["next", "ugv_critic_hidden"],
                           "is_init": torch.zeros_like(batch["is_init"])}, batch_size=batch.shape)
    with torch.no_grad():
        expected = model.critic(one_step)["ugv", "state_value"]
    torch.testing.assert_close(data["next", "ugv", "state_value"], expected, rtol=0, atol=1e-6)
    assert data["ugv", "advantage"].shape == data["ugv", "value_target"].shape == (16, 8, 2, 1)
    if critic == "shared":
        assert torch.equal(collected[..., 0, :], collected[..., 1, :])
    else:
        assert not torch.equal(collected[..., 0, :], collected[..., 1, :])


def test_recurrent_learns_ugv_navigation():
    """GRU policy and critic, twice the MLP smoke test's budget (40k frames, ~6 s): success 0.00 ->
    1.00 and return -55 -> +4.4..+5.0 with seeds 0-4 (model, env and eval env seeds varied together)."""
    env = UGVEnv(num_envs=64, n_ugvs=1, n_targets=1, n_obstacles=0, n_terrain=0, max_steps=50, seed=0)
    eval_env = UGVEnv(num_envs=128, n_ugvs=1, n_targets=1, n_obstacles=0, n_terrain=0, max_steps=50, seed=4321)
    model = MAPPO(env, seed=0, verbose=0, frames_per_batch=2048, minibatch_size=512, epochs=4, lr=1e-3,
                  recurrent=True, sequence_length=16)
    before = evaluate_policy(model, eval_env, 128)
    model.learn(40_000)
    after = evaluate_policy(model, eval_env, 128)
    assert after["ugv"]["mean_reward"] > before["ugv"]["mean_reward"] + 30, (before, after)
    assert after["success_rate"] >= 0.6 and before["success_rate"] <= 0.2, (before, after)


def test_recurrent_save_load_and_predict_on_tensordicts(tmp_path):
    from torchrl.envs import TransformedEnv
    from torchrl.envs.utils import step_mdp

    model = MAPPO(tiny_env(), seed=2, verbose=0, **RECURRENT).learn(256)
    loaded = MAPPO.load(model.save(tmp_path / "gru.pt"), env=tiny_env())
    assert_same_state(parameters(model), parameters(loaded))
    outputs = []
    for m in (model, loaded):
        env = tiny_env(seed=9)
        td, actions = env.reset(), []
        for _ in range(5):  # the hidden state travels in the tensordict from step to step
            td = m.predict(td)
            actions.append(td["ugv", "action"].clone())
            td = step_mdp(env.step(td))
        assert td["ugv_actor_hidden"].abs().sum() > 0
        outputs.append(torch.stack(actions))
    torch.testing.assert_close(outputs[0], outputs[1], rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="recurrent MAPPO carries a hidden state"):
        model.predict(np.zeros((2, model.spec.observation_dim), np.float32))
    # Without the transform the policy keeps its memory as with it (no episode restarts in between).
    rollout = TransformedEnv(tiny_env(seed=9), model.env_transform()).rollout(5, model.deterministic_policy())
    assert rollout.shape == (16, 5) and rollout["is_init"][:, 0].all() and not rollout["is_init"][:, 1:].any()
    assert rollout["ugv_actor_hidden"][:, 1:].abs().sum() > 0
    torch.testing.assert_close(rollout["ugv", "action"].transpose(0, 1), outputs[0], rtol=0, atol=1e-6)
    # The mission's controller carries the hidden state the same way, and drops finished episodes' states.
    from meancrft_rl.mission.controllers import ModelController

    controller = ModelController(model)
    observations, actions = rollout["ugv", "observation"].detach().numpy(), rollout["ugv", "action"].detach().numpy()
    for t in range(5):
        np.testing.assert_allclose(controller(observations[:, t]), actions[:, t], atol=1e-6)
    keep = np.arange(16) % 2 == 0
    before = controller.hidden[torch.as_tensor(keep)].clone()
    controller.keep(keep)
    torch.testing.assert_close(controller.hidden, before)


def test_recurrent_batch_must_split_into_sequences():
    model = MAPPO(tiny_env(), verbose=0, **dict(RECURRENT, sequence_length=3, minibatch_size=66, frames_per_batch=128))
    with pytest.raises(ValueError, match="sequence_length=3 must divide the 8 steps"):
        model.learn(128)
