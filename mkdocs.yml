site_name: meancrft_rl
site_description: Mean-shift zoning and multi-agent RL (MADDPG, MAPPO) for UAV-UGV coalitions, on TorchRL
docs_dir: docs
site_dir: site
strict: true

theme:
  name: readthedocs

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - Architecture: architecture.md
      - Environments: environments.md
      - Zoning: zoning.md
      - Mission: mission.md
      - Algorithms: algorithms.md
      - Configuration: configuration.md
  - The paper and this project: paper.md
  - Results: results.md
  - Benchmarks: benchmarks.md
  - API reference:
      - world: api/world.md
      - envs: api/envs.md
      - algos: api/algos.md
      - zoning: api/zoning.md
      - mission: api/mission.md
      - policies: api/policies.md
      - viz: api/viz.md
      - pipeline: api/pipeline.md
