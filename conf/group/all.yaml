defaults:
  - group_schema
  - _self_

# Both stages in order: UGVs, demos, UAVs.
stages: [ugv, uav]
