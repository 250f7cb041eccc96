# The docs site: `mkdocs build --strict` (run by .ci/run) writes it to out/site; `mkdocs serve` shows it live.
site_name: fuzzyslip
site_description: Adaptive fuzzy control of a skid-steered robot with wheel slip, as FMI co-simulation
docs_dir: docs
site_dir: out/site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Using it:
      - Command line: cli.md
      - Scenario files: scenarios.md
      - Python API: api.md
      - API reference: reference.md
      - Our FMUs in your tool: tools.md
      - Bring your own plant: plants.md
      - Sweeps: sweeps.md
      - Calibration: calibration.md
      - SSP: ssp.md
  - The models:
      - Models: model.md
      - Controllers: controllers.md
      - Reproduction: reproduction.md
  - How it works:
      - Orchestrator: orchestrator.md
      - FMUs: fmus.md
      - Reliability: reliability.md
      - Performance: performance.md
      - Testing: testing.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
