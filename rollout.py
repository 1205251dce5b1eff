"""Scripted rollout of UGVEnv and UAVEnv with pictures (Hydra): ``python rollout.py episodes=100``.

The same program as the ``meancrft-rollout`` console script; ``python rollout.py --help`` lists its keys.
"""

from meancrft_rl.cli.rollout import main

if __name__ == "__main__":
    main()
