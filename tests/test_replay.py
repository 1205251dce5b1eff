"""CompactReplayBuffer against TorchRL's plain replay buffer on batches of a real env."""

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import RandomPolicy

from meancrft_rl.algos.replay import CompactReplayBuffer
from meancrft_rl.envs import UGVEnv

G, ENVS, T = "ugv", 4, 3


@pytest.fixture(scope="module")
def batches():
    """Batches of two collectors in a row (the second resets the envs), short episodes."""
    torch.manual_seed(0)
    env = UGVEnv(num_envs=ENVS, n_ugvs=2, max_steps=5, seed=0)
    out = []
    for _ in range(2):
        collector = Collector(env, RandomPolicy(env.full_action_spec), frames_per_batch=ENVS * T,
                              total_frames=6 * ENVS * T, auto_register_policy_transforms=False)
        out += [b.clone() for b in collector]
        collector.shutdown()
    assert sum(int(b["next", G, "done"].any(-2).sum()) for b in out) >= 8  # episode ends are exercised
    return out


def plain_buffer(capacity):
    return TensorDictReplayBuffer(storage=LazyTensorStorage(capacity), batch_size=8)


def plain_rows(batch):
    """What MADDPG puts in its plain buffer today."""
    return batch.select(*CompactReplayBuffer(1, 1, G, num_envs=1).keys).reshape(-1)


def stored(plain):
    return plain.storage.get(slice(0, len(plain))).exclude("index")


def assert_same(a, b):
    """Same keys, batch sizes, dtypes and bits."""
    assert set(a.keys(True, True)) == set(b.keys(True, True)) and a.batch_size == b.batch_size
    for key in a.keys(True, True):
        x, y = a.get(key), b.get(key)
        assert x.dtype == y.dtype and x.shape == y.shape and torch.equal(x, y), key
    assert a.get(G).batch_size == b.get(G).batch_size and a.get(("next", G)).batch_size == b.get(("next", G)).batch_size


def flat(td):
    """One row of float64 values per transition, to compare sets of transitions."""
    return torch.cat([td.get(k).reshape(len(td), -1).double() for k in sorted(td.keys(True, True), key=str)], 1)


def contains(big, small):
    return bool((flat(small)[:, None] == flat(big)[None]).all(-1).any(1).all())


@pytest.mark.parametrize("storage", [None, LazyMemmapStorage])
def test_same_transitions_as_the_plain_buffer_through_episode_ends_wrap_around_and_a_new_collector(batches, storage):
    capacity = 50  # not a multiple of the 12-frame batch: the overwrite boundary falls inside a batch
    compact = CompactReplayBuffer(capacity, 8, G, num_envs=ENVS, spare_cells=2 * capacity, storage=storage)
    plain = plain_buffer(capacity)
    for batch in batches:
        compact.extend(batch)
        plain.extend(plain_rows(batch))
        assert len(compact) == len(plain)
        assert_same(compact.transitions(), stored(plain))
    assert len(compact) == capacity
    got = compact.transitions()
    done = got["next", G, "done"].any(-2).squeeze(-1)
    assert done.any()  # terminal next observations are the env's, not the reset observation
    torch.manual_seed(3)
    sample = compact.sample()
    assert sample.batch_size == (8,) and sample[G, "observation"].dtype == torch.float32
    assert contains(got, sample)


def test_an_unbatched_env_batch_of_shape_T(batches):
    compact, plain = CompactReplayBuffer(20, 4, G, num_envs=1, spare_cells=20), plain_buffer(20)
    for batch in batches:
        compact.extend(batch[1])
        plain.extend(plain_rows(batch[1]))
    assert_same(compact.transitions(), stored(plain))


def test_short_spare_cells_drop_the_oldest_transitions_early_and_stay_exact(batches):
    capacity = 50
    compact = CompactReplayBuffer(capacity, 8, G, num_envs=ENVS, spare_cells=0)
    everything = plain_buffer(10_000)
    for batch in batches:
        compact.extend(batch)
        everything.extend(plain_rows(batch))
    assert 0 < len(compact) < capacity
    assert contains(stored(everything)[-capacity:], compact.transitions())
    assert contains(compact.transitions(), compact.sample(64))


def test_float16_halves_the_observation_bytes_within_5e_4(batches):
    full, half = (CompactReplayBuffer(50, 8, G, num_envs=ENVS, observation_dtype=dtype, spare_cells=100)
                  for dtype in (torch.float32, torch.float16))
    for batch in batches:
        full.extend(batch)
        half.extend(batch)
    a, b = full.transitions(), half.transitions()
    for key in a.keys(True, True):
        assert torch.allclose(a.get(key).float(), b.get(key).float(), rtol=0, atol=5e-4), key
    assert torch.equal(a[G, "action"], b[G, "action"])
    observations = full.num_cells * a[G, "observation"][0].nbytes
    assert full.nbytes() - half.nbytes() == observations // 2


def test_nbytes_is_about_half_the_plain_buffer_and_the_uav_figures(batches):
    capacity = 50
    compact, plain = CompactReplayBuffer(capacity, 8, G, num_envs=ENVS), plain_buffer(capacity)
    assert compact.nbytes() == 0
    for batch in batches:
        compact.extend(batch)
        plain.extend(plain_rows(batch))
    n, obs_dim = batches[0][G, "observation"].shape[-2:]
    assert compact.nbytes() == CompactReplayBuffer.bytes_for(capacity, n, obs_dim, 2, num_envs=ENVS)
    plain_bytes = plain.storage._storage.bytes()
    assert plain_bytes == capacity * (2 * n * obs_dim * 4 + n * 2 * 4 + n * 4 + 2 * n + 8)
    per_transition = CompactReplayBuffer.bytes_for(10**6, n, obs_dim, 2, num_envs=ENVS) / 10**6
    assert per_transition < 0.6 * plain_bytes / capacity  # 304 * 17/16 (spare) + 44 = 367 vs 644 bytes
    today = {8: 7_608, 16: 19_304}
    for n_uavs, obs_dim in ((8, 117), (16, 149)):
        for dtype in (torch.float32, torch.float16):
            total = CompactReplayBuffer.bytes_for(10**6, n_uavs, obs_dim, 2, num_envs=256, observation_dtype=dtype)
            print(f"{n_uavs} UAVs {dtype}: {total / 1e6:.0f} B/transition, {total / 1e9:.2f} GB for 10^6 "
                  f"(plain: {today[n_uavs]} B, {today[n_uavs] / 1e3:.2f} GB)")
    assert CompactReplayBuffer.bytes_for(10**6, 8, 117, 2, num_envs=256, observation_dtype=torch.float16) < 3e9


def test_state_dict_round_trip_samples_identically_and_keeps_linking(batches, tmp_path):
    make = lambda: CompactReplayBuffer(40, 16, G, num_envs=ENVS, spare_cells=40)  # noqa: E731
    original, plain = make(), plain_buffer(40)
    for batch in batches[:7]:
        original.extend(batch)
        plain.extend(plain_rows(batch))
    torch.save(original.state_dict(), tmp_path / "replay.pt")
    restored = make()
    restored.load_state_dict(torch.load(tmp_path / "replay.pt", weights_only=True))
    torch.manual_seed(5)
    a = original.sample()
    torch.manual_seed(5)
    assert_same(a, restored.sample())
    for batch in batches[7:]:  # the carried last observations were restored too
        restored.extend(batch)
        plain.extend(plain_rows(batch))
    assert_same(restored.transitions(), stored(plain))


def test_load_state_dict_refuses_another_configuration(batches):
    source = CompactReplayBuffer(40, 16, G, num_envs=ENVS)
    source.extend(batches[0])
    state = source.state_dict()
    for other in (CompactReplayBuffer(41, 16, G, num_envs=ENVS), CompactReplayBuffer(40, 16, "uav", num_envs=ENVS),
                  CompactReplayBuffer(40, 16, G, num_envs=ENVS, observation_dtype=torch.float16)):
        with pytest.raises(ValueError, match="replay buffer state was made with"):
            other.load_state_dict(state)
    wider = CompactReplayBuffer(40, 16, G, num_envs=ENVS)
    wider.extend(batches[0])
    state["cells"] = torch.zeros(5, 3, 7)
    with pytest.raises(ValueError, match=r"entries of \(shape, dtype\)"):
        wider.load_state_dict(state)


def test_extend_names_missing_keys_and_a_wrong_number_of_envs(batches):
    compact = CompactReplayBuffer(40, 16, G, num_envs=ENVS)
    with pytest.raises(ValueError, match="terminated"):
        compact.extend(batches[0].exclude(("next", G, "terminated")))
    with pytest.raises(ValueError, match="num_envs=4"):
        compact.extend(batches[0][:2])
    with pytest.raises(RuntimeError, match="empty"):
        compact.sample()
    compact.extend(batches[0])
    compact.empty()
    assert len(compact) == 0 and compact.nbytes() == 0
