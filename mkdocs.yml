site_name: mwa_kernels
site_description: Nonlinear vibration analysis of moment wheel assemblies on ball bearings (Wang et al., J. Sound Vib. 2017), batched in Taichi
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

# docs/hooks.py makes the home page out of the README (one text, not two)
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  figures/

nav:
  - Home: index.md
  - User guide: guide.md
  - The model: model.md
  - Line catalogue: lines.md
  - Study files: studies.md
  - Campaign files: campaign.md
  - From a test campaign to a calibrated wheel: identification.md
  - What the wheel puts into the spacecraft: disturbance.md
  - Into Basilisk, s2e-core, 42 and ROSS: export.md
  - A report of a result: report.md
  - Validation: validation.md
  - Performance: performance.md
  - API reference:
      - Overview: api.md
      - mwa_kernels: api/mwa_kernels.md
      - mwa_kernels.bearing: api/bearing.md
      - mwa_kernels.system: api/system.md
      - mwa_kernels.linear: api/linear.md
      - mwa_kernels.dynamics: api/dynamics.md
      - mwa_kernels.spectra: api/spectra.md
      - mwa_kernels.study: api/study.md
      - mwa_kernels.disturbance: api/disturbance.md
      - mwa_kernels.io: api/io.md
      - mwa_kernels.plotting: api/plotting.md
      - mwa_kernels.steady: api/steady.md
      - mwa_kernels.tolerance: api/tolerance.md
      - mwa_kernels.identify: api/identify.md
      - mwa_kernels.export: api/export.md
      - mwa_kernels.report: api/report.md

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  # the equations of docs/model.md, $...$ and $$...$$: written as \( \) and \[ \] for MathJax
  - pymdownx.arithmatex:
      generic: true

# MathJax typesets them in the reader's browser, loaded from its CDN when a page is viewed: the site
# builds offline (nothing is fetched at build time); without the network a page shows the TeX source
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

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
            show_submodules: false
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            heading_level: 2
