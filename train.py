"""Train UGVs, then UAVs on recorded UGV demos (Hydra): ``python train.py algo=mappo group=uav``.

The same program as the ``meancrft-train`` console script; see docs/configuration.md.
"""

from meancrft_rl.cli.train import main

if __name__ == "__main__":
    main()
