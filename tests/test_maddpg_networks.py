"""MADDPG's networks: the critics (agent-centric, per agent, multi-head), the shared actor, the
actor penalty and the soft target update."""

import math

import numpy as np
import pytest
import torch
from conftest import assert_same
from maddpg_cases import model, small_env

from meancrft_rl.algos.maddpg import MADDPG, AgentCentricCritic, CentralisedCritic
from meancrft_rl.algos.maddpg_networks import PerAgentCritic

torch.set_num_threads(1)


def test_critic_own_action_gradient_matches_paper():
    """With own_action_grad, d(sum_i Q_i)/d a_j = dQ_j/d a_j; values are unchanged."""
    torch.manual_seed(0)
    critic = CentralisedCritic(3, 4, 2, (16,), torch.nn.ReLU, own_action_grad=True)
    obs, act = torch.randn(5, 3, 4), torch.randn(5, 3, 2, requires_grad=True)
    q = critic(obs, act)
    assert q.shape == (5, 3, 1)
    torch.testing.assert_close(q, critic(obs, act.detach()))
    (grad,) = torch.autograd.grad(q.sum(), act)
    for j in range(3):
        a = act.detach().clone().requires_grad_()
        plain = critic.net(torch.cat([obs.flatten(-2), a.flatten(-2)], -1))[:, j].sum()
        (g,) = torch.autograd.grad(plain, a)
        torch.testing.assert_close(grad[:, j], g[:, j])


def test_agent_centric_critic_reads_each_agent_first():
    torch.manual_seed(0)
    critic = AgentCentricCritic(3, 4, 2, (16,), torch.nn.ReLU, own_action_grad=True)
    obs, act = torch.randn(5, 3, 4), torch.randn(5, 3, 2)
    q = critic(obs, act)
    assert q.shape == (5, 3, 1)
    for i in range(3):  # Q_i is the shared network on (o_i, o_i+1, o_i+2, a_i, a_i+1, a_i+2)
        order = [(i + k) % 3 for k in range(3)]
        x = torch.cat([obs[:, order].flatten(-2), act[:, order].flatten(-2)], -1)
        torch.testing.assert_close(q[:, i], critic.net(x))
    shift = [1, 2, 0]  # relabelling the agents relabels their values
    torch.testing.assert_close(critic(obs[:, shift], act[:, shift]), q[:, shift])
    act.requires_grad_()
    (grad,) = torch.autograd.grad(critic(obs, act).sum(), act)  # own gradient: dQ_j / d a_j only
    plain = AgentCentricCritic(3, 4, 2, (16,), torch.nn.ReLU, own_action_grad=False)
    plain.net = critic.net
    for j in range(3):
        a = act.detach().clone().requires_grad_()
        (g,) = torch.autograd.grad(plain(obs, a)[:, j].sum(), a)
        torch.testing.assert_close(grad[:, j], g[:, j])


def test_per_agent_critic_is_a_network_per_agent_over_all_observations_and_actions():
    torch.manual_seed(0)
    critic = PerAgentCritic(3, 4, 2, (16, 16), torch.nn.ReLU, own_action_grad=True)
    obs, act = torch.randn(5, 3, 4), torch.randn(5, 3, 2)
    q = critic(obs, act)
    assert q.shape == (5, 3, 1) and critic(obs[0], act[0]).shape == (3, 1)
    assert critic(obs.expand(7, 5, 3, 4), act.expand(7, 5, 3, 2)).shape == (7, 5, 3, 1)
    assert sum(p.numel() for p in critic.parameters()) == 3 * ((3 * 6 + 1) * 16 + 17 * 16 + 17)  # 3 networks
    x = torch.cat([obs.flatten(-2), act.flatten(-2)], -1)  # every agent's observation, then every action
    for i in range(3):  # Q_i is network i (its own parameters) on the joint input
        with critic.net.params[i].to_module(critic.net._empty_net):
            torch.testing.assert_close(q[:, i], critic.net._empty_net(x))
    assert not torch.allclose(q[:, 0], q[:, 1])
    for i in range(3):  # perturbing network i changes Q_i only
        perturbed = PerAgentCritic(3, 4, 2, (16, 16), torch.nn.ReLU)
        perturbed.load_state_dict(critic.state_dict())
        with torch.no_grad():
            for w in perturbed.net.params.values(True, True):
                w[i] += 0.1
        changed = (perturbed(obs, act) - q).abs().amax(dim=(0, 2)) > 1e-4
        assert changed.tolist() == [j == i for j in range(3)], i


def test_per_agent_critic_own_action_gradient():
    """With own_action_grad, dQ_i/da_j = 0 for j != i and dQ_i/da_i is the plain critic's;
    the values are unchanged; without it every Q_i reaches every action."""
    torch.manual_seed(0)
    critic = PerAgentCritic(3, 4, 2, (16,), torch.nn.ReLU, own_action_grad=True)
    plain = PerAgentCritic(3, 4, 2, (16,), torch.nn.ReLU, own_action_grad=False)
    plain.load_state_dict(critic.state_dict())
    obs, act = torch.randn(5, 3, 4), torch.randn(5, 3, 2, requires_grad=True)
    torch.testing.assert_close(critic(obs, act), plain(obs, act))
    for i in range(3):
        (own,) = torch.autograd.grad(critic(obs, act)[:, i].sum(), act)
        (full,) = torch.autograd.grad(plain(obs, act)[:, i].sum(), act)
        for j in range(3):
            if j == i:
                assert own[:, j].abs().sum() > 0
                torch.testing.assert_close(own[:, j], full[:, j])
            else:
                assert torch.equal(own[:, j], torch.zeros_like(own[:, j])) and full[:, j].abs().sum() > 0


@pytest.mark.parametrize("critic", ["agent_centric", "per_agent", "multi_head"])
def test_each_critic_trains_and_round_trips(critic, tmp_path):
    m = model(critic=critic)
    m.learn(256)
    assert m.num_updates > 0 and math.isfinite(m.last_losses["loss_value"])
    loaded = MADDPG.load(m.save(tmp_path / "m.pt"), env=small_env(seed=99))
    assert type(loaded.critic.module) is type(m.critic.module) and loaded.config.critic == critic
    assert_same(m.get_parameters(), loaded.get_parameters())  # actor, critic, both targets, both optimizers
    td = small_env(seed=5).reset()
    td["ugv", "action"] = torch.rand(*td["ugv", "observation"].shape[:-1], 2) * 2 - 1
    torch.testing.assert_close(m.critic(td.clone())["ugv", "state_action_value"],
                               loaded.critic(td.clone())["ugv", "state_action_value"])


def test_shared_actor_with_agent_id():
    m = model(share_actor_params=True)
    count = lambda x: sum(p.numel() for p in x.actor.parameters())
    d, h = m.spec.observation_dim, 32
    assert count(m) == (d + 2) * h + h + h * h + h + h * 2 + 2  # one network, input + 2-agent one-hot
    assert count(model()) == 2 * (d * h + h + h * h + h + h * 2 + 2)  # one network per agent
    obs = np.zeros((2, m.spec.observation_dim), np.float32)  # same observation for both agents
    action = m.predict(obs)
    assert not np.allclose(action[0], action[1])  # the one-hot agent index tells them apart
    m.learn(128)
    assert m.num_updates > 0


def test_actor_param_penalty_is_the_mean_squared_pre_tanh_output():
    m = model(actor_param_penalty=0.5)
    m.learn(64)  # warm-up batch only: fills the buffer
    sample = m.replay_buffer.sample()
    param = m.actor[0](sample.select(("ugv", "observation")))["ugv", "param"]
    torch.testing.assert_close(m._losses(sample)["loss_actor_param_penalty"], 0.5 * param.pow(2).mean())
    assert "loss_actor_param_penalty" not in model(actor_param_penalty=0.0)._losses(sample)


def test_actor_param_penalty_keeps_the_actor_off_the_tanh_bounds():
    observation = small_env(seed=3).reset()

    def mean_abs_param(penalty):
        m = model(actor_param_penalty=penalty, actor_lr=1e-2)
        m.learn(640)
        return m.actor[0](observation.clone())["ugv", "param"].abs().mean().item()

    assert mean_abs_param(10.0) < 0.5 * mean_abs_param(0.0)


@pytest.mark.parametrize("critic", ["multi_head", "agent_centric", "per_agent"])
def test_soft_target_update(critic):
    m = model(tau=0.25, critic=critic)
    m.learn(64)  # warm-up batch only: fills the buffer
    before = {k: v.clone() for k, v in m.loss.target_value_network_params.flatten_keys(".").items()}
    m._update(m.replay_buffer.sample())
    after = m.loss.target_value_network_params.flatten_keys(".")
    online = m.loss.value_network_params.flatten_keys(".")
    for k in before:
        if before[k].is_floating_point():
            torch.testing.assert_close(after[k], 0.75 * before[k] + 0.25 * online[k].detach())
        else:  # agent_centric's agent order, a buffer
            assert torch.equal(after[k], before[k]) and torch.equal(after[k], online[k])
