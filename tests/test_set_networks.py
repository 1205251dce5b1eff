"""Count-invariant networks (``MAPPO(network="set")``): the order of entities and agents and the
number of either change nothing but what they should, and one model acts in every count."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings, strategies as st

from meancrft_rl.algos import MADDPG, MAPPO
from meancrft_rl.algos.checkpoint import layout_blocks
from meancrft_rl.algos.set_networks import SetCritic, SetEncoder, SetPolicy, SetQCritic
from meancrft_rl.envs import UAVEnv, UGVEnv
from meancrft_rl.world import PhysicsConfig
from meancrft_rl.mission.controllers import ModelController

from conftest import assert_same

ENV = dict(n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1)
MADDPG_SET = dict(network="set", share_actor_params=True, actor_agent_id=False)


@pytest.fixture(scope="module")
def model():
    m = MAPPO(UGVEnv(num_envs=16, seed=0, **ENV), "ugv", network="set", frames_per_batch=512, minibatch_size=256,
              verbose=0)
    return m.learn(512)  # trained a little: weights away from their initial symmetry


def _observations(n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, seed=0):
    env = UGVEnv(num_envs=8, n_ugvs=n_ugvs, n_targets=n_targets, n_obstacles=n_obstacles, n_terrain=n_terrain, seed=seed)
    return env, env.reset()["ugv", "observation"]


def _permute_block(obs, layout, name, order):
    block = layout[name]
    out = obs.clone()
    entities = obs[..., block.slice].unflatten(-1, (block.slots, len(block.fields)))
    out[..., block.slice] = entities[..., order, :].flatten(-2)
    return out


@settings(max_examples=20, deadline=None)
@given(st.permutations(range(4)), st.permutations(range(3)), st.permutations(range(2)))
def test_permuting_entities_changes_no_action(model, targets, obstacles, others):
    env, obs = _observations(n_ugvs=3, n_targets=4)
    model.use_observation_layout(env.observation_layout("ugv"))
    layout = env.observation_layout("ugv")
    permuted = obs
    for name, order in (("targets", targets), ("obstacles", obstacles), ("others", others)):
        permuted = _permute_block(permuted, layout, name, list(order))
    np.testing.assert_allclose(model.predict(permuted.numpy()), model.predict(obs.numpy()), atol=1e-5)


def test_permuting_agents_permutes_their_actions_and_values(model):
    env, obs = _observations(n_ugvs=3)
    model.use_observation_layout(env.observation_layout("ugv"))
    order = [2, 0, 1]
    np.testing.assert_allclose(model.predict(obs[:, order].numpy()), model.predict(obs.numpy())[:, order], atol=1e-5)
    blocks = layout_blocks(env.observation_layout("ugv"))
    for per_agent in (False, True):
        critic = SetCritic(blocks, (16, 16), torch.nn.Tanh, 8, per_agent=per_agent)
        torch.testing.assert_close(critic(obs[:, order]), critic(obs)[:, order], atol=1e-5, rtol=0)
        if not per_agent:  # one value for the team, whatever the agents' order
            torch.testing.assert_close(critic(obs)[:, :1].expand(-1, 3, -1), critic(obs))


def test_absent_slots_change_nothing():
    """The same entities with more (absent) slots give the same output: the count of slots is free."""
    env2, obs2 = _observations(n_obstacles=2, seed=3)
    small, large = env2.observation_layout("ugv"), layout_blocks(env2.observation_layout("ugv"))
    large = [dict(b, slots=5) if b["name"] == "obstacles" else b for b in large]
    policy = SetPolicy(layout_blocks(small), 4, (16, 16), torch.nn.Tanh, 8)
    block = small["obstacles"]
    pad = torch.zeros(*obs2.shape[:-1], 3 * len(block.fields))
    pad[..., block.fields.index("gap")::len(block.fields)] = 1.0  # absent slots: zeros, gap 1
    padded = torch.cat([obs2[..., :block.stop], pad, obs2[..., block.stop:]], -1)
    expected = policy(obs2)
    policy.encoder.use_layout(large)
    torch.testing.assert_close(policy(padded), expected, atol=1e-6, rtol=0)


POOLING_LAYOUT = [{"name": "self_position", "slots": 1, "fields": ["x", "y"]},
                  {"name": "targets", "slots": 4, "fields": ["dx", "dy", "present"]}]


@pytest.mark.parametrize("entity_context", [False, True])
def test_pooling_is_the_mean_and_max_over_each_rows_present_entities(entity_context):
    """The packed pooling against a row-by-row reference, with its gradient; a row without
    present entities pools to zeros. With ``entity_context`` each entity is read beside its
    row's fixed features."""
    encoder = SetEncoder(POOLING_LAYOUT, (8,), torch.nn.Tanh, 6, entity_context=entity_context)
    rows = torch.randn(5, 2 + 4 * 3, dtype=torch.float64)
    entities = rows[:, 2:].unflatten(-1, (4, 3))
    entities[..., 2] = torch.tensor([[1, 0, 1, 1], [0, 0, 0, 0], [0, 1, 0, 0], [1, 1, 1, 1], [0, 0, 1, 0]])
    fixed = rows[:, :2]
    encoder.double()
    mean, top = encoder._pool("targets", entities, present=2, context=fixed if entity_context else None)
    mlp = encoder.entity["targets"]
    assert mlp[0].in_features == 3 + 2 * entity_context

    def encoded(r):
        present = entities[r][entities[r, :, 2] > 0.5]
        if entity_context:
            present = torch.cat([present, fixed[r].expand(len(present), 2)], -1)
        return mlp(present)

    for r in range(5):
        h = encoded(r)
        torch.testing.assert_close(mean[r], h.mean(0) if len(h) else torch.zeros(6, dtype=torch.float64))
        torch.testing.assert_close(top[r], h.amax(0) if len(h) else torch.zeros(6, dtype=torch.float64))
    weight = mlp[0].weight
    grad = torch.autograd.grad((mean.sum() + top.sum()), weight)[0]
    expected = torch.autograd.grad(sum(encoded(r).mean(0).sum() + encoded(r).amax(0).sum() for r in (0, 2, 3, 4)),
                                   weight)[0]
    torch.testing.assert_close(grad, expected)


def test_entity_context_makes_the_entity_encodings_depend_on_the_agents_own_features():
    """Other fixed features (the agent moved) with the same entity fields change the entities'
    encodings with ``entity_context`` only."""
    rows = torch.randn(3, 2 + 4 * 3)
    entities = rows[:, 2:].unflatten(-1, (4, 3))
    entities[..., 2] = 1.0
    moved = rows[:, :2] + 1.0
    for context, changes in ((False, False), (True, True)):
        encoder = SetEncoder(POOLING_LAYOUT, (8,), torch.nn.Tanh, 6, entity_context=context)
        here = encoder._pool("targets", entities, 2, rows[:, :2] if context else None)
        there = encoder._pool("targets", entities, 2, moved if context else None)
        assert (not torch.allclose(here[0], there[0])) == changes


@settings(max_examples=10, deadline=None)
@given(st.permutations(range(4)), st.permutations(range(3)), st.permutations(range(3)))
def test_with_entity_context_permuting_entities_changes_nothing_and_agents_permute_outputs(targets, obstacles, agents):
    env, obs = _observations(n_ugvs=3, n_targets=4)
    layout, blocks = env.observation_layout("ugv"), layout_blocks(env.observation_layout("ugv"))
    torch.manual_seed(0)
    policy = SetPolicy(blocks, 4, (16, 16), torch.nn.Tanh, 8, entity_context=True)
    critic = SetCritic(blocks, (16, 16), torch.nn.Tanh, 8, per_agent=True, entity_context=True)
    q_critic = SetQCritic(blocks, 2, (16, 16), torch.nn.Tanh, 8, entity_context=True)
    permuted = _permute_block(_permute_block(obs, layout, "targets", list(targets)), layout, "obstacles", list(obstacles))
    actions = torch.randn(*obs.shape[:-1], 2)
    order = list(agents)
    for net in (policy, critic):
        torch.testing.assert_close(net(permuted), net(obs), atol=1e-5, rtol=0)
        torch.testing.assert_close(net(obs[:, order]), net(obs)[:, order], atol=1e-5, rtol=0)
    torch.testing.assert_close(q_critic(permuted, actions), q_critic(obs, actions), atol=1e-5, rtol=0)
    torch.testing.assert_close(q_critic(obs[:, order], actions[:, order]), q_critic(obs, actions)[:, order],
                               atol=1e-5, rtol=0)


@pytest.mark.parametrize("n_ugvs", [1, 2, 4])
@pytest.mark.parametrize("entities", [(1, 1, 0), (6, 6, 2)])
def test_one_model_acts_in_every_count(model, tmp_path, n_ugvs, entities):
    model.save(tmp_path / "ugv.pt")
    n_targets, n_obstacles, n_terrain = entities
    env = UGVEnv(num_envs=4, n_ugvs=n_ugvs, n_targets=n_targets, n_obstacles=n_obstacles, n_terrain=n_terrain, seed=1)
    loaded = MAPPO.load(tmp_path / "ugv.pt", env=env, verbose=0)
    assert loaded.spec.n_agents == n_ugvs and loaded.spec.observation_dim == env.observation_layout("ugv").dim
    rollout = env.rollout(5, loaded.deterministic_policy())
    action = rollout["ugv", "action"]
    assert action.shape == (4, 5, n_ugvs, 2) and torch.isfinite(action).all() and action.abs().max() <= 1
    loaded.learn(512)  # and trains there


def test_save_and_load_without_an_env_predict_the_same(model, tmp_path):
    env, obs = _observations()
    model.use_observation_layout(env.observation_layout("ugv"))
    model.save(tmp_path / "m.pt")
    loaded = MAPPO.load(tmp_path / "m.pt", verbose=0)
    np.testing.assert_allclose(loaded.predict(obs.numpy()), model.predict(obs.numpy()), atol=1e-6)
    loaded.predict(np.zeros((5, 3, obs.shape[-1]), np.float32))  # any number of agents


def test_the_mission_controller_acts_for_all_agents_at_once(model):
    env, obs = _observations(n_ugvs=4, n_targets=3)
    controller = ModelController(model, env.observation_layout("ugv"))
    assert controller.n_agents is None
    np.testing.assert_allclose(controller(obs.numpy()), model.predict(obs.numpy()), atol=1e-6)


def test_a_uav_model_with_a_per_agent_critic_trains():
    model = MAPPO(UAVEnv(num_envs=16, n_ugvs=2, n_uavs=4), "uav", network="set", critic="per_agent",
                  frames_per_batch=512, minibatch_size=256, verbose=0).learn(512)
    assert model.num_updates > 0 and np.isfinite(model.last_losses["loss"])


@pytest.mark.parametrize("kwargs, message", [
    (dict(network="set", recurrent=True), "network='set' is one feed-forward policy"),
    (dict(network="set", share_params=False), "network='set' is one feed-forward policy"),
    (dict(network="deep"), "network"),
    (dict(entity_context=True), "entity_context=True is a setting of the set network"),
    (dict(network="set", entity_context=1), "entity_context"),
])
def test_bad_network_settings_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MAPPO(UGVEnv(num_envs=2), "ugv", **kwargs)


def test_layouts_a_set_network_cannot_read_are_refused(model, tmp_path):
    with pytest.raises(ValueError, match="fixed-slot networks"):
        MAPPO(UGVEnv(num_envs=2), "ugv", verbose=0).use_observation_layout(UGVEnv(num_envs=2).observation_layout("ugv"))
    with pytest.raises(ValueError, match="a set network reads the blocks"):
        model.use_observation_layout(UAVEnv(num_envs=2).observation_layout("uav"))
    finer = UGVEnv(num_envs=2, physics=PhysicsConfig(clearance_range=3.0)).observation_layout("ugv")
    with pytest.raises(ValueError, match="'obstacles': model has 5 m per unit, environment has 3 m per unit"):
        model.use_observation_layout(finer)
    encoder = SetEncoder(layout_blocks(UGVEnv(num_envs=2).observation_layout("ugv")), (8, 8), torch.nn.Tanh, 4)
    with pytest.raises(ValueError, match="reads observations of size"):
        encoder(torch.zeros(3, encoder.observation_dim + 1))
    model.save(tmp_path / "ugv.pt")
    with pytest.raises(ValueError, match="unknown group 'ugv'"):
        MAPPO.load(tmp_path / "ugv.pt", env=UAVEnv(num_envs=2), verbose=0)


def test_a_maddpg_set_model_trains_and_acts_in_other_counts(tmp_path):
    model = MADDPG(UGVEnv(num_envs=16, seed=0, **ENV), "ugv", frames_per_batch=256, warmup_frames=256, batch_size=128,
                   verbose=0, **MADDPG_SET).learn(512)
    assert model.num_updates > 0
    model.save(tmp_path / "m.pt")
    env = UGVEnv(num_envs=4, n_ugvs=4, n_targets=5, n_obstacles=6, n_terrain=2, seed=2)
    loaded = MADDPG.load(tmp_path / "m.pt", env=env, verbose=0)
    action = env.rollout(4, loaded.deterministic_policy())["ugv", "action"]
    assert action.shape == (4, 4, 4, 2) and torch.isfinite(action).all() and action.abs().max() <= 1
    assert loaded.learn(256).num_timesteps == 768


def test_the_set_q_critic_is_agent_equivariant_and_takes_each_agents_own_action_gradient():
    env, obs = _observations(n_ugvs=3)
    critic = SetQCritic(layout_blocks(env.observation_layout("ugv")), 2, (16, 16), torch.nn.Tanh, 8)
    action = torch.randn(8, 3, 2)
    order = [1, 2, 0]
    torch.testing.assert_close(critic(obs[:, order], action[:, order]), critic(obs, action)[:, order], atol=1e-5, rtol=0)
    with_grad = action.clone().requires_grad_(True)
    q = critic(obs, with_grad)
    torch.testing.assert_close(q, critic(obs, action), atol=1e-6, rtol=0)  # the same values
    grad = torch.autograd.grad(q[:, 0].sum(), with_grad)[0]
    assert grad[:, 0].abs().sum() > 0 and (grad[:, 1:] == 0).all()  # Q_0 moves with a_0 only (paper eq. 3)
    q_all = SetQCritic(layout_blocks(env.observation_layout("ugv")), 2, (16, 16), torch.nn.Tanh, 8,
                       own_action_grad=False)(obs, with_grad)
    assert torch.autograd.grad(q_all[:, 0].sum(), with_grad)[0][:, 1:].abs().sum() > 0


@pytest.mark.parametrize("kwargs", [dict(network="set"), dict(MADDPG_SET, critic="per_agent"),
                                    dict(MADDPG_SET, actor_agent_id=True)])
def test_maddpg_set_networks_need_one_shared_actor_and_the_agent_centric_critic(kwargs):
    with pytest.raises(ValueError, match="network='set' acts for any number of agents"):
        MADDPG(UGVEnv(num_envs=2), "ugv", **kwargs)


def test_maddpg_entity_context_needs_the_set_network():
    with pytest.raises(ValueError, match="MADDPG entity_context=True is a setting of the set network"):
        MADDPG(UGVEnv(num_envs=2), "ugv", entity_context=True)


@pytest.mark.parametrize("algo", ["mappo", "maddpg"])
def test_a_model_with_entity_context_trains_saves_and_loads_into_other_counts(algo, tmp_path):
    env = UAVEnv(num_envs=16, n_ugvs=2, n_uavs=4, seed=0)
    if algo == "mappo":
        model = MAPPO(env, "uav", network="set", entity_context=True, frames_per_batch=512, minibatch_size=256,
                      verbose=0).learn(512)
    else:
        model = MADDPG(env, "uav", entity_context=True, frames_per_batch=256, warmup_frames=256, batch_size=128,
                       verbose=0, **MADDPG_SET).learn(512)
    assert model.num_updates > 0 and model.config.entity_context
    model.save(tmp_path / "m.pt")
    other = UAVEnv(num_envs=4, n_ugvs=1, n_uavs=2, seed=1)
    loaded = type(model).load(tmp_path / "m.pt", env=other, verbose=0)
    assert loaded.config.entity_context
    obs = other.reset()["uav", "observation"].numpy()
    model.use_observation_layout(other.observation_layout("uav"))
    np.testing.assert_allclose(loaded.predict(obs), model.predict(obs), atol=1e-6)


def test_set_env_trains_one_mappo_model_across_agent_and_entity_counts():
    model = MAPPO(UGVEnv(num_envs=16, seed=0, **ENV), "ugv", network="set", frames_per_batch=256, minibatch_size=128,
                  verbose=0)
    for n_ugvs in (1, 4, 2):
        env = UGVEnv(num_envs=16, n_ugvs=n_ugvs, n_targets=(1, 6), n_obstacles=(1, 6), n_terrain=(0, 2), seed=n_ugvs)
        model.set_env(env)
        assert model.spec.n_agents == n_ugvs and model.observation_layout == layout_blocks(env.observation_layout("ugv"))
        model.learn(256)
    assert model.num_timesteps == 768 and model.num_updates > 0


def _maddpg_across(seed=0):
    """A MADDPG set model built for 4 UGVs, and envs of 1 and 4 UGVs (paper entity ranges)."""
    envs = {n: UGVEnv(num_envs=8, n_ugvs=n, n_targets=(1, 6), n_obstacles=(1, 6), seed=n) for n in (1, 4)}
    model = MADDPG(envs[4], "ugv", seed=seed, verbose=0, frames_per_batch=64, batch_size=32, warmup_frames=0,
                   buffer_size=1000, **MADDPG_SET)
    return model, envs


def test_set_env_trains_one_maddpg_model_across_agent_counts_with_a_replay_buffer_per_count(tmp_path):
    model, envs = _maddpg_across()
    for n in (1, 4, 1):
        model.set_env(envs[n])
        model.learn(64)
        assert model.spec.n_agents == n
    assert len(model.replay_buffer) == 128, "the 1-UGV buffer holds both of its stretches"
    assert model.replay_buffer.sample()["ugv", "observation"].shape[1] == 1
    model.set_env(envs[4])
    assert len(model.replay_buffer) == 64 and model.replay_buffer.sample()["ugv", "observation"].shape[1] == 4
    assert model.num_updates == 3 * model.config.gradient_steps
    # Every layout's buffer goes to the file and comes back, whichever count the loader starts in.
    path = model.save_replay_buffer(tmp_path / "rb.pt")
    fresh = _maddpg_across(seed=1)[0]
    fresh.load_replay_buffer(path)
    for n in (1, 4):
        fresh.set_env(envs[n])
        model.set_env(envs[n])
        assert_same(fresh.replay_buffer.state_dict(), model.replay_buffer.state_dict())


def test_set_env_keeps_the_counts_where_the_model_needs_them():
    with pytest.raises(ValueError, match=r"n_agents: model has 2, environment has 3.*fixed-slot networks"):
        MAPPO(UGVEnv(num_envs=4), "ugv", verbose=0).set_env(UGVEnv(num_envs=4, n_ugvs=3))
    with pytest.raises(ValueError, match="unknown group 'ugv'"):
        MAPPO(UGVEnv(num_envs=4), "ugv", network="set", verbose=0).set_env(UAVEnv(num_envs=4))
    same = MADDPG(UGVEnv(num_envs=4), "ugv", verbose=0, noise="ou")
    same.set_env(UGVEnv(num_envs=4, seed=7))  # the same counts: fine, with the OU state declared again
    wrapped = same.env
    same.set_env(same.env)  # its own env back (train_group after learn_across): not wrapped twice
    assert same.env is wrapped
    assert same.learn(same.config.frames_per_batch).num_timesteps == same.config.frames_per_batch


PAPER_UAV_POINTS = [(1, 2), (2, 8), (4, 16)]
"""The (UGVs, UAVs) points of the paper-scale UAV targets (issue: policies at the paper's scale)."""


def test_one_uav_set_model_trains_at_every_count_and_radius_of_the_papers_ranges():
    """R = 25 m with 1-6 obstacles, R = 10 m (in a 20 m arena) with 1-3: every point accepted,
    trained on, and acted in with the same weights."""
    worlds = [dict(zone_radius=25.0, n_obstacles=(1, 6)), dict(zone_radius=10.0, arena_radius=20.0, n_obstacles=(1, 3))]
    first = UAVEnv(num_envs=8, n_ugvs=2, n_uavs=8, seed=0, **worlds[1])
    model = MAPPO(first, "uav", network="set", frames_per_batch=128, minibatch_size=64, verbose=0)
    for world in worlds:
        for n_ugvs, n_uavs in PAPER_UAV_POINTS:
            env = UAVEnv(num_envs=8, n_ugvs=n_ugvs, n_uavs=n_uavs, seed=n_uavs, **world)
            model.set_env(env)
            model.learn(128)
            action = env.rollout(3, model.deterministic_policy())["uav", "action"]
            assert action.shape == (8, 3, n_uavs, 2) and torch.isfinite(action).all() and action.abs().max() <= 1
    assert model.num_timesteps == 6 * 128 and model.num_updates > 0
