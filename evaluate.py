"""Evaluate trained models in the mission against the baselines (Hydra):
``python evaluate.py run=<train.py run directory> mission.episodes=1000``.

The same program as the ``meancrft-evaluate`` console script; see docs/configuration.md.
"""

from meancrft_rl.cli.evaluate import main

if __name__ == "__main__":
    main()
