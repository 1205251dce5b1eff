defaults:
  - default
  - _self_

# 4 UGVs + 8 UAVs (the vehicle-mix experiment).
n_ugvs: 4
n_uavs: 8
