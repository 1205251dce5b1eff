defaults:
  - group_schema
  - _self_

# Stage 1 only: train the UGVs.
stages: [ugv]
