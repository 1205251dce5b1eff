defaults:
  - group_schema
  - _self_

# Stage 2 only: record demos with ugv_model=<checkpoint> (or train a UGV model first), train the UAVs.
stages: [uav]
