# python rollout.py [episodes=500] [seed=0] [threads=1] [hydra.run.dir=<folder>]
defaults:
  - rollout_schema
  - _self_

episodes: 500   # fresh episodes per environment
seed: 0
threads: 1      # torch threads; 1 is fastest on 2 shared cores (docs/benchmarks.md)

hydra:
  help:
    app_name: meancrft-rollout (python rollout.py)
    template: |-
      ${hydra.help.app_name}: the scripted potential-field controller on UGVEnv and UAVEnv (their
      defaults) over fresh episodes. Prints a table and writes summary.json, <env>_state.png and
      <env>_episode.gif to the run folder (runs/<date>/<time>/).

        python rollout.py episodes=100 seed=1
        python rollout.py hydra.run.dir=runs/rollout

      == Config (override any key: foo=value) ==
      $CONFIG
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
