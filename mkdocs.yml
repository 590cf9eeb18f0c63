site_name: faultgen
site_description: Synthetic rolling-bearing fault vibration data from a physics model, for machine learning
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own machine: own-machine.md
  - User guide:
      - Commands and Python API: commands.md
      - The model: model.md
      - Sweeps and backends: sweeps.md
      - Training, evaluation and adaptation: machine-learning.md
      - Predictions: predictions.md
      - Real records: real-records.md
      - Prognostics: prognostics.md
      - What you see when something goes wrong: failures.md
      - Integrity: integrity.md
  - Reference:
      - Configuration keys: reference/keys.md
      - Record format: record-format.md
      - Architecture: architecture.md
  - Validation:
      - Overview: validation/index.md
      - Table 2 of the paper: validation/table2.md
      - Likeness to real records: validation/likeness.md
      - Sim-to-real: validation/sim-to-real.md
      - Adaptation: validation/adaptation.md
      - Cost: validation/cost.md
      - Predictions on the CWRU records: validation/predictions.md
      - Prognostics on the PRONOSTIA runs: validation/prognostics.md
      - Integrity, what the checks cost: validation/integrity.md
      - Your own machine, on three rigs: validation/own-machine.md
  - Changelog: changelog.md
