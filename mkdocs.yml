site_name: sfcore
site_description: Plan robot-arm motions whose disturbance-induced end-point error runs along the path
repo_url: https://github.com/sfcore/sfcore
docs_dir: docs
site_dir: site
strict: true
# pages are page.html, not page/index.html, so that the site works opened from disk (file://)
use_directory_urls: false
hooks:
  - mkdocs_hooks.py   # MathJax copied from a Python package into the site: maths offline
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Installation: install.md
  - Quick start: quickstart.md
  - Tutorials:
      - The Python API: tutorials/python-api.md
      - Notebooks and the 3-D view: tutorials/notebooks.md
      - "Notebook: the reference arm": notebooks/01_reference_arm.ipynb
      - "Notebook: a UR5 in 3-D": notebooks/02_ur5_3d.ipynb
      - "Notebook: the closed loop": notebooks/03_closed_loop.ipynb
      - Batch runs, sweeps and the suite: tutorials/batch.md
      - Under the arm's own feedback: tutorials/closed-loop.md
      - Your own planner, controller or noise model: tutorials/own-kinds.md
  - The paper's experiment: paper.md
  - The arm suite: suite.md
  - Which motion to run: which-motion.md
  - The noise models: noise.md
  - Results under feedback and noise: results.md
  - Prediction and gain tuning: prediction.md
  - Performance: performance.md
  - Design notes: DESIGN.md
  - How sfcore is built: architecture.md
  - API reference:
      - The arm: api/arm.md
      - Output controllability: api/controllability.md
      - Planning: api/planning.md
      - Simulation and statistics: api/simulation.md
      - Controllers: api/control.md
      - Prediction: api/prediction.md
      - Pictures: api/viz.md
      - Errors and warnings: api/exceptions.md
      - The application wing: api/runs.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
extra_javascript:
  - javascripts/mathjax.js
  - javascripts/mathjax/tex-mml-chtml.js   # copied in by mkdocs_hooks.py, no CDN
plugins:
  - search
  - offline             # search and navigation from file:// as well
  - mkdocs-jupyter:
      execute: true          # the notebooks appear with their outputs, run when the site is built
      cache: false           # its cache key ignores the environment: a build under MPLBACKEND=Agg cached no figures
      include: ["notebooks/*.ipynb"]
      allow_errors: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]   # the checkout's sources, whatever is installed
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
            heading_level: 2
