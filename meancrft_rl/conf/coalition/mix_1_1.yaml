defaults:
  - default
  - _self_

# 1 UGVs + 1 UAVs (the vehicle-mix experiment).
n_ugvs: 1
n_uavs: 1
