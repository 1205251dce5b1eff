defaults:
  - default
  - _self_

# 2 UGVs + 6 UAVs (the vehicle-mix experiment).
n_ugvs: 2
n_uavs: 6
