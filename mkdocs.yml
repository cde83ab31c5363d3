site_name: auv-gym
site_description: Gymnasium benchmark of the ODIN AUV on SE(3), with the thesis' geometric integrators and almost-global controller
docs_dir: docs
exclude_docs: |
  *.py
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - The model: model.md
  - "Thrusters: allocation, saturation, failure": thrusters.md
  - The disturbed world: disturbances.md
  - Sensors and the navigation filter: sensors.md
  - "AUVTrack-v0: unseen references": track.md
  - Using auv-gym from other RL libraries: other_libraries.md
  - Results: results.md
  - "Statistics of the comparison: paired, two-stage, success": statistics.md
  - "Results, second edition (in progress)": edition2.md
  - "NMPC: the model-predictive baseline": nmpc.md
  - "auv_gym.jax: the differentiable twin": jax.md
  - Performance: performance.md
  - Sweeps on Ray: sweeps.md
  - "Tuning: one machine for controllers and RL": tuning.md
  - Thesis reproduction: thesis_reproduction.md
  - API reference:
      - Overview: api/index.md
      - auv_gym.so3: api/so3.md
      - auv_gym.params: api/params.md
      - auv_gym.thrusters: api/thrusters.md
      - auv_gym.simulator: api/simulator.md
      - auv_gym.integrators: api/integrators.md
      - auv_gym.references, trajectories: api/references.md
      - auv_gym.missions: api/missions.md
      - auv_gym.control: api/control.md
      - auv_gym.disturbances: api/disturbances.md
      - auv_gym.sensors, estimator: api/sensors.md
      - auv_gym.envs: api/envs.md
      - auv_gym.jax: api/jax.md
      - auv_gym.validation, baselines.io: api/utilities.md
      - baselines.policies: api/policies.md
      - baselines.harness: api/harness.md
      - baselines.studies: api/studies.md
      - baselines.cli: api/cli.md
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
