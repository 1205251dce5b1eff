"""Other people's environments: a PettingZoo ParallelEnv batched for training
(meancrft_rl.envs.third_party), its groups discoverable, and the algorithms training on it."""

import functools
import warnings

import gymnasium
import numpy as np
import pytest
import torch
from pettingzoo import ParallelEnv
from torchrl.envs.utils import check_env_specs

from meancrft_rl.algos import MADDPG, MAPPO, evaluate_policy, group_names
from meancrft_rl.envs.third_party import default_group_map, pettingzoo_env


class Chase(ParallelEnv):
    """Two ``runner`` agents and one ``tagger`` on a line, continuous actions in [0, 1]; every
    episode lasts ``max_steps`` steps (truncation), except that it terminates when a runner
    reaches the end."""

    metadata = {"name": "chase_v0"}

    def __init__(self, max_steps=5):
        self.possible_agents = ["runner_0", "runner_1", "tagger"]
        self.max_steps = max_steps
        self.rng = np.random.default_rng()

    def observation_space(self, agent):
        return gymnasium.spaces.Box(-np.inf, np.inf, (3,), np.float32)

    def action_space(self, agent):
        return gymnasium.spaces.Box(0.0, 1.0, (2,), np.float32)

    def _obs(self):
        return {a: self.pos.astype(np.float32) for a in self.agents}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.pos = self.rng.uniform(-1, 1, 3)
        self.t = 0
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        self.pos = self.pos + 0.1 * np.array([actions[a][0] - actions[a][1] for a in self.possible_agents])
        rewards = {a: float(-abs(self.pos[i])) for i, a in enumerate(self.agents)}
        terminated = bool(np.abs(self.pos[:2]).max() > 3)
        truncated = self.t >= self.max_steps
        obs = self._obs()
        terms = {a: terminated for a in self.agents}
        truncs = {a: truncated for a in self.agents}
        infos = {a: {} for a in self.agents}
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos


class Leaver(Chase):
    """An agent leaves the episode before the others: not supported by the batched env."""

    def step(self, actions):
        obs, rewards, terms, truncs, infos = super().step(actions)
        obs.pop("tagger", None)
        return obs, rewards, terms, truncs, infos


@pytest.mark.parametrize("num_workers", [1, 2])
def test_batched_copies(num_workers):
    env = pettingzoo_env(Chase, num_envs=4, num_workers=num_workers)
    try:
        assert env.batch_size == torch.Size([4])
        assert env.group_map == {"runner": ["runner_0", "runner_1"], "tagger": ["tagger"]}
        assert group_names(env) == ["runner", "tagger"]
        assert env.full_observation_spec["runner", "observation"].shape == (4, 2, 3)
        assert env.full_action_spec["tagger", "action"].shape == (4, 1, 2)
        check_env_specs(env)
        env.set_seed(0)
        rollout = env.rollout(12, break_when_any_done=False)
        assert rollout.batch_size == torch.Size([4, 12])
        assert rollout["next", "runner", "reward"].shape == (4, 12, 2, 1)
        assert rollout["next", "done"][:, 4].all() and not rollout["next", "done"][:, :4].any()  # 5-step episodes
        # copies differ (one seed each) and reproduce with the same seed
        first = rollout[:, 0]["runner", "observation"]
        assert not torch.equal(first[0], first[1])
        env.set_seed(0)
        assert torch.equal(env.reset()["runner", "observation"], first)
    finally:
        env.close()


def test_groups_discoverable_from_pettingzoo_env():
    assert group_names(Chase()) == ["runner", "tagger"]
    assert default_group_map(["agent_0", "agent_1", "adversary_0", "solo"]) == {
        "agent": ["agent_0", "agent_1"], "adversary": ["adversary_0"], "solo": ["solo"]}
    with pytest.raises(ValueError, match=r"the environment's groups are \['runner', 'tagger'\]"):
        MAPPO(pettingzoo_env(Chase, num_envs=2), verbose=0)


def test_group_names_of_torchrl_serial_env():
    """TorchRL's SerialEnv of PettingZooWrapper: group names from the specs (hasattr recursed)."""
    from torchrl.envs import SerialEnv
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = SerialEnv(2, lambda: PettingZooWrapper(Chase(), use_mask=False, categorical_actions=False))
        assert group_names(env) == ["runner", "tagger"]
        env.close(raise_if_closed=False)


def test_bad_inputs():
    with pytest.raises(ValueError, match="num_workers"):
        pettingzoo_env(Chase, num_envs=2, num_workers=3)
    with pytest.raises(ValueError, match="every agent exactly once"):
        pettingzoo_env(Chase, num_envs=1, group_map={"runner": ["runner_0"]})
    env = pettingzoo_env(Leaver, num_envs=1)
    env.reset()
    with pytest.raises(ValueError, match="left the episode early"):
        env.rand_step()


def test_worker_error_is_reported():
    def broken():
        raise RuntimeError("cannot build")

    with pytest.raises(RuntimeError):
        pettingzoo_env(broken, num_envs=2, num_workers=2)


@pytest.mark.parametrize("algo", ["MAPPO", "MADDPG"])
def test_tiny_learn_on_batched_pettingzoo_env(algo):
    env = pettingzoo_env(functools.partial(Chase, max_steps=4), num_envs=8)
    from tensordict.nn import TensorDictModule

    other = {"tagger": TensorDictModule(lambda obs: torch.full(obs.shape[:-1] + (2,), 0.5),
                                        in_keys=[("tagger", "observation")], out_keys=[("tagger", "action")])}
    if algo == "MAPPO":
        model = MAPPO(env, group="runner", other_policies=other, verbose=0, frames_per_batch=64, minibatch_size=32, epochs=1)
    else:
        model = MADDPG(env, group="runner", other_policies=other, verbose=0, frames_per_batch=32, batch_size=16,
                       warmup_frames=32, gradient_steps=1)
    model.learn(128)
    assert model.num_timesteps == 128 and model.num_updates > 0
    with pytest.warns(UserWarning, match="no \\('info', 'success'\\)"):
        result = evaluate_policy(model, env, n_eval_episodes=8)
    assert np.isfinite(result["runner"]["mean_reward"]) and np.isnan(result["success_rate"])
    env.close()


def test_mpe2_simple_spread():
    simple_spread_v3 = pytest.importorskip("mpe2.simple_spread_v3", reason="mpe2 is not installed (pip install -e '.[dev]')")
    env = pettingzoo_env(functools.partial(simple_spread_v3.parallel_env, continuous_actions=True, max_cycles=5), num_envs=4)
    assert group_names(env) == ["agent"] and env.batch_size == torch.Size([4])
    model = MAPPO(env, group="agent", verbose=0, frames_per_batch=40, minibatch_size=20, epochs=1)
    model.learn(40)
    assert model.num_timesteps == 40
    env.close()
