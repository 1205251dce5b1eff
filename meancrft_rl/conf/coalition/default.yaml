defaults:
  - coalition_schema
  - _self_

# The vehicle mix of the mission, the zone radius R and K coalitions per zone (null: all
# coalitions serve each zone together). The paper's main setting: 2 UGVs + 8 UAVs, R = 25 m.
n_ugvs: 2
n_uavs: 8
zone_radius: 25.0
coalitions_per_zone: null
