site_name: wbmc
site_description: >-
  Attractor-based whole-body torque control of humanoids (Moro et al. 2013), in the browser
docs_dir: docs
exclude_docs: |
  hooks/
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
hooks:
  - docs/hooks/scene_reference.py
validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
nav:
  - Home: index.md
  - Using it:
      - The playground: playground.md
      - Teaching with it: teaching.md
      - Headless runs and compare: headless.md
      - Scenes: scenes.md
      - Scene file reference: scene-reference.md
      - Bring your robot: robots.md
      - Realism: realism.md
      - Tuning the weights: tuning.md
  - Programming:
      - The library: library.md
      - Adding an attractor: add-attractor.md
      - Adding a view: add-view.md
      - Design decisions: design.md
  - Figures and limits:
      - Measured figures: measured.md
      - Known limitations: limitations.md
      - Reliability and security: reliability.md
