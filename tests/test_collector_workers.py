"""Multi-process collection (``collector_workers``): the workers step copies of the env with
seeds of their own and act with the weights (and warm-up state) the learner has now."""

import copy
import pickle

import pytest
import torch
from tensordict import TensorDict

from meancrft_rl.algos import MADDPG, MAPPO
from meancrft_rl.algos.callbacks import BaseCallback
from meancrft_rl.envs import UAVEnv, UGVEnv


class Batches(BaseCallback):
    """Keeps each collected batch with what the model's current weights make of it."""

    def __init__(self, replay):
        super().__init__()
        self.replay, self.seen = replay, []

    def _on_batch(self, batch):
        self.seen.append((batch, self.replay(self.model, batch)))


def _deterministic_actions(model, batch):
    obs = batch.get(("ugv", "observation"))
    return torch.as_tensor(model.predict(obs.flatten(0, 1).numpy())).reshape(batch.get(("ugv", "action")).shape)


class Holder:
    def __init__(self, actor):
        self.actor = actor


def _actor_loc(model, batch):
    obs = batch.get(("ugv", "observation"))
    td = TensorDict({"ugv": TensorDict({"observation": obs}, batch_size=obs.shape[:3])}, batch_size=obs.shape[:2])
    with torch.no_grad():
        return model.actor(td).get(("ugv", "loc"))


def test_maddpg_workers_act_with_the_trained_weights_after_the_warmup():
    env = UGVEnv(num_envs=8, seed=0)
    model = MADDPG(env, "ugv", collector_workers=2, frames_per_batch=256, warmup_frames=256, batch_size=128,
                   sigma_init=0.0, sigma_end=0.0, verbose=0)
    seen = Batches(_deterministic_actions)
    model.learn(768, callback=seen)
    assert [b.shape for b, _ in seen.seen] == [torch.Size([16, 16])] * 3  # [workers * num_envs, T]
    (first, first_policy), *later = seen.seen
    assert (first.get(("ugv", "action")) - first_policy).abs().max() > 0.1  # warm-up: uniform random actions
    for batch, policy in later:  # no noise: the workers' actions are the learner's actor's
        assert torch.allclose(batch.get(("ugv", "action")), policy, atol=1e-6)
    assert model.num_timesteps == 768 and model.num_updates > 0


@pytest.mark.parametrize("recurrent", [False, True])
def test_mappo_workers_collect_with_the_current_policy_from_seeds_of_their_own(recurrent, monkeypatch):
    import torchrl

    monkeypatch.setattr(torchrl, "_THREAD_POOL_INIT", 4)  # as when torchrl was imported before threads were set
    env = UGVEnv(num_envs=8, seed=0)
    model = MAPPO(env, "ugv", collector_workers=2, frames_per_batch=256, minibatch_size=128, recurrent=recurrent,
                  sequence_length=8, verbose=0)
    seen = Batches(lambda m, b: None if recurrent else _actor_loc(m, b))
    threads = torch.get_num_threads()
    model.learn(512, callback=seen)
    assert torch.get_num_threads() == threads  # the learner keeps its threads
    assert [b.shape for b, _ in seen.seen] == [torch.Size([16, 16])] * 2
    first = seen.seen[0][0].get(("ugv", "observation"))[:, 0]
    assert not torch.allclose(first[:8], first[8:])  # the two workers draw different episodes
    if not recurrent:
        for batch, loc in seen.seen:  # the second batch was collected with the weights of the first update
            assert torch.allclose(batch.get(("ugv", "loc")), loc, atol=1e-5)
    else:
        assert seen.seen[1][0].get("ugv_actor_hidden").abs().sum() > 0
    assert model.num_timesteps == 512 and model.num_updates > 0


class Snapshots(BaseCallback):
    """Keeps each batch and the actor's weights before training (``weights[0]``) and after each batch's updates."""

    def _on_training_start(self, total_timesteps):
        self.batches, self.weights = [], [copy.deepcopy(self.model.actor.state_dict())]

    def _on_batch(self, batch):
        self.batches.append(batch)

    def _on_iteration_end(self):
        self.weights.append(copy.deepcopy(self.model.actor.state_dict()))


def _async_run(seed=0):
    env = UGVEnv(num_envs=8, seed=seed)
    model = MAPPO(env, "ugv", async_collection=True, frames_per_batch=128, minibatch_size=64, lr=0.01, seed=seed,
                  verbose=0)
    seen = Snapshots()
    model.learn(128 * 4, callback=seen)
    return model, seen


def test_an_async_worker_acts_with_the_weights_trained_before_the_batch_in_between():
    model, seen = _async_run()
    assert [b.shape for b in seen.batches] == [torch.Size([8, 16])] * 4  # one worker's [num_envs, T]
    actor = copy.deepcopy(model.actor)
    for j, batch in enumerate(seen.batches):
        # weights[i]: after the updates on batches < i. Batch j was collected while the learner
        # trained on batch j - 1, with the weights from before.
        actor.load_state_dict(seen.weights[max(j - 1, 0)])
        assert torch.allclose(batch.get(("ugv", "loc")), _actor_loc(Holder(actor), batch), atol=1e-6), j
    trained = [not torch.equal(w, w0) for w, w0 in zip(seen.weights[2].values(), seen.weights[0].values())]
    assert any(trained)  # the last batches acted with trained weights, not the initial ones
    assert model.num_timesteps == 512 and model.num_updates > 0


def test_an_async_run_is_the_same_for_the_same_seed():
    (first, seen), (again, seen_again) = _async_run(), _async_run()
    for a, b in zip(seen.batches, seen_again.batches):
        assert torch.equal(a.get(("ugv", "action")), b.get(("ugv", "action")))
    for a, b in zip(first.actor.state_dict().values(), again.actor.state_dict().values()):
        assert torch.equal(a, b)


@pytest.mark.parametrize("value", [0, -1, True, 1.5, "2"])
def test_collector_workers_must_be_a_positive_integer(value):
    with pytest.raises(ValueError, match="collector_workers must be an integer >= 1"):
        MAPPO(UGVEnv(num_envs=4), "ugv", collector_workers=value)


@pytest.mark.parametrize("value", [1, "yes", None])
def test_async_collection_must_be_a_bool(value):
    with pytest.raises(ValueError, match="async_collection must be True or False"):
        MAPPO(UGVEnv(num_envs=4), "ugv", async_collection=value)


def test_frames_per_batch_must_hold_whole_steps_of_every_worker():
    model = MAPPO(UGVEnv(num_envs=8), "ugv", collector_workers=3, frames_per_batch=256, minibatch_size=128, verbose=0)
    with pytest.raises(ValueError, match=r"multiple of the environment's num_envs=8 x collector_workers=3"):
        model.learn(256)


def test_an_env_that_cannot_be_pickled_is_refused_by_name():
    env = UGVEnv(num_envs=8)
    env.task.hook = lambda: None  # a local function: pickle refuses it
    model = MAPPO(env, "ugv", collector_workers=2, frames_per_batch=256, minibatch_size=128, verbose=0)
    with pytest.raises(ValueError, match="collector_workers=2 sends a copy of the environment.*UGVEnv cannot be pickled"):
        model.learn(256)


@pytest.mark.parametrize("make", [lambda: UGVEnv(num_envs=3, seed=5), lambda: UAVEnv(num_envs=3, seed=5)])
def test_an_env_pickles_as_its_task_after_it_was_stepped(make):
    env = make()
    env.rollout(3, break_when_any_done=False)
    copy = pickle.loads(pickle.dumps(env))
    assert type(copy) is type(env) and copy.batch_size == env.batch_size
    assert copy.observation_spec == env.observation_spec
    state = env.random_state()
    copy.set_random_state(state)
    env.set_random_state(state)
    assert torch.equal(copy.reset()[env.groups[0], "observation"], env.reset()[env.groups[0], "observation"])


def test_load_takes_collector_workers(tmp_path):
    env = UGVEnv(num_envs=8)
    MAPPO(env, "ugv", frames_per_batch=256, minibatch_size=128, verbose=0).save(tmp_path / "m.pt")
    assert MAPPO.load(tmp_path / "m.pt", env=env, collector_workers=2, verbose=0).collector_workers == 2
