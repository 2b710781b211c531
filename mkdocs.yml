site_name: maglev-jax
site_description: A differentiable JAX simulator of a maglev vehicle on a flexible guideway
docs_dir: docs

# Broken links, broken anchors and pages left out of the nav fail `mkdocs build --strict`.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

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
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

# The research notebooks become pages with their outputs (executed at every build in
# their reduced mode; MAGLEV_JAX_DOCS_NOTEBOOKS=full or stored, see docs/hooks/notebooks.py).
hooks:
  - docs/hooks/notebooks.py
exclude_docs: |
  hooks/

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            # The docstrings use "Arguments:", "Returns:", "Raises:" sections (read by the
            # google parser) and "Fields:" blocks (rendered as admonitions). Several list
            # more than one name per line, so the parser's per-entry warnings are off.
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
              returns_named_value: false
              warnings: false
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            members_order: source
            heading_level: 2
            show_signature_annotations: false
            separate_signature: true

nav:
  - Home: index.md
  - The model: model.md
  - Equations (MODEL.md): MODEL.md
  - Command line: cli.md
  - Monte Carlo studies: montecarlo.md
  - Suspension optimisation: optimisation.md
  - Electromagnetic levitation: ems.md
  - Levitation co-design: codesign.md
  - Notebooks:
      - notebooks/01_quickstart.md
      - notebooks/02_speed_sweep_daf.md
      - notebooks/03_roughness_montecarlo.md
      - notebooks/04_suspension_optimization.md
      - notebooks/05_ems_levitation_stability.md
      - notebooks/06_levitation_codesign.md
      - notebooks/07_ride_comfort.md
  - Performance: performance.md
  - Benchmark report: benchmarks.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - API reference:
      - api/index.md
      - The model: api/model.md
      - Outputs: api/outputs.md
      - Solvers: api/solvers.md
      - Input and output: api/io.md
      - Studies: api/studies.md
      - Paper reproduction: api/paper.md
      - Validation: api/validation.md
      - Command line: api/cli.md
  - Development log: dev/log.md
