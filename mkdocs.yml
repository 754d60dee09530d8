# The documentation site: `make docs` builds it into site/ (offline: no fonts, scripts or
# pages fetched at build time or when reading it).  The reference pages are generated from the
# package while building (docs/hooks.py, mkdocstrings).
site_name: scarasim
site_description: Model, simulate and verify SCARA robots driven by DC servo motors
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # the built site also reads as files, without a web server

extra:
  generator: false  # no "Made with" link out of the site

theme:
  name: material
  font: false  # no web fonts: the reader's system fonts
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

exclude_docs: |
  *.py
  __pycache__/

hooks:
  - docs/hooks.py

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The paper's cases: paper-cases.md
  - Robot files: robot-files.md
  - Drilling jobs: drilling-jobs.md
  - Studies and tuning: studies.md
  - Servo control: control.md
  - Verification: verification.md
  - Loop analysis and motion: loop-analysis.md
  - FMU and ROS 2: fmu.md
  - Tutorials:
      - tutorials/index.md
      - The paper's three cases: tutorials/01_paper_cases.md
      - Your own robot file: tutorials/02_robot_file.md
      - A drilling job: tutorials/03_drilling_job.md
      - A design study on Dask: tutorials/04_dask_study.md
  - The model: model.md
  - Architecture: architecture.md
  - API reference:
      - api/index.md
      - Robots and kinematics: api/robot.md
      - Dynamics and drives: api/dynamics.md
      - Simulation: api/simulation.md
      - References and trajectories: api/motion.md
      - Loop analysis: api/loop.md
      - Drilling jobs: api/drilling.md
      - Design studies: api/sweep.md
      - Export and verification: api/engines.md
  - CLI reference: cli.md

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            docstring_section_style: list
            extensions:
              - docs/griffe_docstrings.py:ScarasimDocstrings
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            show_if_no_docstring: false
