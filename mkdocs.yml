site_name: ccm_opt
site_description: The collision cone method of reactive obstacle avoidance, on CasADi and Ipopt
docs_dir: docs
exclude_docs: |
  *.py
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
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            # the names each namespace lists in __all__, in that order; a name added to an
            # __all__ is documented without editing a page
            filters: public
            members_order: __all__
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            extensions:
              - docs/symbolic_signatures.py:SymbolicSignatures
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
hooks:
  - docs/hooks.py
nav:
  - Home: index.md
  - Capabilities:
      - The radius optimization: radius.md
      - Replaying the maneuver: replay.md
      - Many encounters at once: batch.md
      - 3D avoidance: 3d.md
      - Moving obstacles: intruders.md
      - Separation standards and geodetic positions: safety.md
      - Safety assessment: assessment.md
      - Sensors: sensors.md
      - Many obstacles: fields.md
      - Vehicle dynamics: dynamics.md
      - The optimal avoidance trajectory: optimal.md
      - Direct experimentation and sweeps: sweeps.md
      - Command line: cli.md
      - Flying the law: flying.md
      - The thesis's tables: thesis.md
      - Studies and figures: studies.md
  - Trusting the answers: trust.md
  - Speed: speed.md
  - Developing ccm_opt: develop.md
  - API reference:
      - ccm_opt: api/index.md
      - ccm_opt.models: api/models.md
      - ccm_opt.optimize: api/optimize.md
      - ccm_opt.sim: api/sim.md
      - ccm_opt.sim.guidance: api/guidance.md
      - ccm_opt.ocp: api/ocp.md
      - ccm_opt.studies: api/studies.md
      - ccm_opt.studies.safety: api/safety.md
      - ccm_opt.export: api/export.md
      - ccm_opt.plots: api/plots.md
      - ccm_opt.cli: api/cli.md
