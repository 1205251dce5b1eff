defaults:
  - group_schema
  - _self_

# The whole pipeline: UGVs, demos, UAVs, then the mission against the baselines and report.md.
stages: [ugv, uav, mission]
