defaults:
  - default
  - _self_

# 3 UGVs + 6 UAVs (the vehicle-mix experiment).
n_ugvs: 3
n_uavs: 6
