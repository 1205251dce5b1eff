"""Why a MADDPG model fails the UAV task: does its actor sit in the tanh's flat corners, and does
its critic know which way an action helps?

    python experiments/maddpg_diagnostics.py benchmarks/results/<run>/best_model.pt [...] [--envs 256]

For each checkpoint (trained by ``benchmarks/learning.py run --algo maddpg --task uav``) the
model flies its own deterministic policy on fresh UAV-task episodes and, over the flying UAVs of
the first 40 steps, prints:

- ``saturated``: the share of action components whose tanh is beyond 0.99;
- ``action cos``: mean cosine between a UAV's action and the direction to its goal (its target,
  or its landing UGV once returning); a policy that flies to its goals scores near 1;
- ``critic cos``: mean cosine between ``grad_(a_i) Q_i`` and the same direction: how well the
  critic has learned that flying toward the goal pays (the progress reward pays 1 per metre).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.learning import make_env, presets  # noqa: E402
from meancrft_rl.algos import MADDPG  # noqa: E402

STEPS = 40


def diagnose(path: Path, envs: int) -> dict[str, float]:
    env = make_env("uav", envs, 5000, presets("maddpg", "uav")[1])
    model = MADDPG.load(path, env=env)
    layout = env.observation_layout("uav")
    totals = {"saturated": [], "action cos": [], "critic cos": []}
    td = env.reset()
    for _ in range(STEPS):
        with torch.no_grad():
            td = model.actor(td)
        observation, action = td["uav", "observation"], td["uav", "action"].clone().requires_grad_()
        (gradient,) = torch.autograd.grad(model.critic.module(observation, action).sum(), action)
        status = observation[..., layout.slice("status")]
        returning, flying = status[..., 0] > 0.5, status[..., 2] > 0.5
        goal = torch.where(returning[..., None], observation[..., layout.slice("nearest_ugv")][..., :2],
                           observation[..., layout.slice("assigned_target")][..., :2])
        totals["saturated"].append((td["uav", "param"].tanh().abs() > 0.99)[flying].float().flatten())
        totals["action cos"].append(torch.cosine_similarity(action.detach(), goal, dim=-1)[flying])
        totals["critic cos"].append(torch.cosine_similarity(gradient, goal, dim=-1)[flying])
        td = env.step(td)["next"]
    return {name: torch.cat(values).mean().item() for name, values in totals.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("models", nargs="+", type=Path)
    parser.add_argument("--envs", type=int, default=256)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| model | saturated | action cos | critic cos |\n|---|---:|---:|---:|")
    for path in args.models:
        d = diagnose(path, args.envs)
        print(f"| {path} | {d['saturated']:.2f} | {d['action cos']:.2f} | {d['critic cos']:.2f} |")


if __name__ == "__main__":
    main()
