# The documentation site: the README's guides, the model reference, the reproduction report and
# the API reference generated from the docstrings. Built offline (no fonts or scripts fetched):
#   make docs            -> site/ (mkdocs build --strict: every warning is an error)
site_name: vswim
site_description: Constrained Stokes dynamics and stroke optimisation of sphere-and-arm micro-robots, in JAX
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Guide: index.md
  - Model reference: model.md
  - Reproduction report: reproduction.md
  - API reference:
      - Overview: api/index.md
      - Simulation: api/dynamics.md
      - Robots: api/robots.md
      - Hydrodynamic models: api/hydro.md
      - Strokes: api/stroke.md
      - Small-amplitude theory: api/small_amplitude.md
      - Closed forms: api/analytic.md
      - Trajectories: api/trajectory.md
      - Objectives: api/objectives.md
      - Optimiser: api/optimise.md
      - Runs and configs: api/app.md
markdown_extensions:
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
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
validation:
  nav:
    omitted_files: warn
  links:
    not_found: warn
    anchors: warn
