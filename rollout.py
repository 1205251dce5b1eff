"""Scripted rollout of UGVEnv and UAVEnv: ``python rollout.py --help``."""

from meancrft_rl.cli.rollout import main

if __name__ == "__main__":
    main()
