"""``learn_across``: one count-invariant model trained in turn in envs of other counts, the env
set by the frame count, the callbacks' schedules running on across the envs."""

import pytest
import torch

from meancrft_rl.algos import (MADDPG, EvalCallback, LambdaCallback, MAPPO, evaluate_policy, learn_across,
                               whole_episode_batches)
from meancrft_rl.envs import UGVEnv

from conftest import assert_same

COUNTS = (1, 2, 4)


def _envs(num_envs=8):
    return [UGVEnv(num_envs=num_envs, n_ugvs=n, n_targets=(1, 3), n_obstacles=(1, 3), seed=n) for n in COUNTS]


def _model(env):
    return MAPPO(env, "ugv", network="set", frames_per_batch=64, minibatch_size=32, epochs=1, verbose=0)


def _agents_per_batch():
    seen = []
    return seen, LambdaCallback(on_batch=lambda model, batch: seen.append(batch["ugv", "observation"].shape[-2]))


def test_the_env_changes_every_switch_every_frames_in_turn():
    envs = _envs()
    model = _model(envs[1])
    seen, callback = _agents_per_batch()
    learn_across(model, envs, 7 * 64, switch_every=128, callback=callback)
    assert seen == [1, 1, 2, 2, 4, 4, 1] and model.num_timesteps == 7 * 64


def test_a_lead_trains_in_the_first_env_alone_before_the_turns():
    envs = _envs()
    model = _model(envs[1])
    seen, callback = _agents_per_batch()
    learn_across(model, envs, 9 * 64, switch_every=128, lead_frames=192, callback=callback)
    assert seen == [1, 1, 1] + [1, 1, 2, 2, 4, 4] and model.num_timesteps == 9 * 64


def test_a_model_resumed_inside_its_lead_finishes_it_then_takes_turns():
    envs = _envs()
    model = _model(envs[0])
    learn_across(model, envs, 64, switch_every=64, lead_frames=128)
    seen, callback = _agents_per_batch()
    learn_across(model, envs, 4 * 64, switch_every=64, lead_frames=128, callback=callback)
    assert seen == [1, 1, 2, 4]


def test_a_resumed_model_goes_on_in_the_env_of_its_frame_count():
    envs = _envs()
    model = _model(envs[0])
    learn_across(model, envs, 192, switch_every=128)  # stopped in the middle of the second env's stretch
    seen, callback = _agents_per_batch()
    learn_across(model, envs, 192, switch_every=128, callback=callback)
    assert seen == [2, 4, 4]


def test_a_maddpg_model_resumed_at_a_stretch_boundary_goes_on_exactly(tmp_path):
    """MADDPG across counts: a replay buffer per count, all saved and restored with the model."""
    def model(env):
        return MADDPG(env, "ugv", network="set", share_actor_params=True, actor_agent_id=False, seed=3,
                      frames_per_batch=64, batch_size=32, warmup_frames=0, buffer_size=1000, verbose=0)

    straight = model(_envs()[2])  # built for 4 UGVs, trained in 1, 2, 4, then 1 again
    learn_across(straight, _envs(), 256, switch_every=64)
    straight.save(tmp_path / "m.pt")
    straight.save_replay_buffer(tmp_path / "rb.pt")
    envs = _envs()
    resumed = MADDPG.load(tmp_path / "m.pt", env=envs[0], verbose=0)
    resumed.load_replay_buffer(tmp_path / "rb.pt")
    learn_across(straight, _envs(), 192, switch_every=64)
    learn_across(resumed, envs, 192, switch_every=64)
    assert_same(straight.get_parameters(), resumed.get_parameters())
    assert_same(straight.replay_buffer.state_dict(), resumed.replay_buffer.state_dict())


def test_the_evaluation_schedule_runs_on_across_the_envs():
    envs = _envs()
    model = _model(envs[1])
    evaluation = EvalCallback(_envs(4)[1], n_eval_episodes=4, eval_freq=192, verbose=0)
    learn_across(model, envs, 6 * 64, switch_every=128, callback=evaluation)
    assert [frames for frames, _ in evaluation.evaluations] == [192, 384]


def test_a_callback_that_stops_ends_training_in_every_env():
    envs = _envs()
    model = _model(envs[0])
    learn_across(model, envs, 640, switch_every=128, callback=LambdaCallback(on_batch=lambda m, b: m.num_timesteps < 192))
    assert model.num_timesteps == 128  # the third batch said stop: dropped untrained, and no other env begins


def test_stretches_hold_whole_episodes():
    # 64 frames per batch: 8 steps of 8 envs, 16 of 4 envs; episodes of 100 steps need 13 and 7 batches
    model = _model(_envs()[0])
    envs = [UGVEnv(num_envs=8, max_steps=100), UGVEnv(num_envs=4, max_steps=100), UGVEnv(num_envs=8, max_steps=24)]
    assert whole_episode_batches(model, envs, 1) == 13
    assert whole_episode_batches(model, envs[1:], 1) == 7
    assert whole_episode_batches(model, envs[2:], 1) == 3
    assert whole_episode_batches(model, envs, 20) == 20  # never fewer than asked for
    assert whole_episode_batches(model, [], 8) == 8


def test_a_stretch_that_cuts_episodes_short_says_so(caplog):
    envs = [UGVEnv(num_envs=8, n_ugvs=n, max_steps=steps) for n, steps in ((1, 16), (2, 40))]
    model = _model(envs[0])
    learn_across(model, envs, 256, switch_every=128)  # 16 steps per env in each stretch
    assert "ends the episodes of envs [1] before their step limits [40]" in caplog.text
    caplog.clear()
    learn_across(model, envs, 640, switch_every=whole_episode_batches(model, envs, 1) * 64)
    assert "ends the episodes" not in caplog.text


@pytest.mark.parametrize("kwargs, message", [
    (dict(envs=[]), "at least one env"),
    (dict(switch_every=100), r"switch_every must be a positive multiple of the model's frames_per_batch \(64\), got 100"),
    (dict(switch_every=0), "switch_every must be a positive multiple"),
    (dict(total_timesteps=0), "total_timesteps must be a positive integer, got 0"),
    (dict(lead_frames=100), r"lead_frames \(frames in envs\[0\] before the turns\) must be 0 or a positive multiple "
                            r"of the model's frames_per_batch \(64\), got 100"),
    (dict(lead_frames=-64), "lead_frames .* got -64"),
    (dict(lead_frames=True), "lead_frames .* got True"),
])
def test_bad_arguments_are_named(kwargs, message):
    envs = _envs(2)
    arguments = {**dict(envs=envs, total_timesteps=64, switch_every=128), **kwargs}
    with pytest.raises(ValueError, match=message):
        learn_across(_model(envs[0]), **arguments)


def test_a_fixed_slot_model_refuses_other_counts_and_says_why():
    envs = _envs(2)
    model = MAPPO(envs[1], "ugv", frames_per_batch=64, minibatch_size=32, verbose=0)
    with pytest.raises(ValueError, match="fixed-slot networks"):
        learn_across(model, envs, 64, switch_every=64)


def test_an_evaluation_in_other_counts_leaves_the_models_own_layout():
    envs = _envs()
    model = _model(envs[1])
    layout, spec = model.observation_layout, model.spec
    result = evaluate_policy(model, envs[2], n_eval_episodes=8)
    assert 0.0 <= result["success_rate"] <= 1.0
    assert model.observation_layout == layout and model.spec == spec


def test_a_stop_asked_on_the_last_update_of_a_stretch_starts_no_other_env():
    envs = _envs()
    model = _model(envs[0])
    seen, record = _agents_per_batch()
    halt = LambdaCallback(on_update=lambda m, losses: m.num_timesteps < 128)  # asked during the stretch's last batch
    learn_across(model, envs, 640, switch_every=128, callback=[record, halt])
    assert seen == [1, 1] and model.num_timesteps == 128


def test_the_episodes_depend_on_the_frame_count_alone():
    def first_observations(seed_env):
        envs = _envs()
        model = _model(envs[0])
        envs[0].set_seed(seed_env)  # whatever state the envs are in, each stretch is seeded anew
        seen = []
        learn_across(model, envs, 64, switch_every=64,
                     callback=LambdaCallback(on_batch=lambda m, batch: seen.append(batch["ugv", "observation"].clone())))
        return seen[0]

    first = first_observations(1)
    assert torch.equal(first, first_observations(2)) and first.abs().sum() > 0


def test_one_progress_bar_spans_every_stretch(capsys):
    envs = _envs()
    learn_across(_model(envs[0]), envs, 4 * 64, switch_every=64, progress_bar=True)
    bars = capsys.readouterr().err
    assert bars.count("256/256") >= 1 and "64/64" not in bars
