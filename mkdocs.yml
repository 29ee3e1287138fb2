site_name: wgshade
site_description: Headless WebGPU shading on lavapipe, proved pixel by pixel against a float64 NumPy reference
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
hooks:
  - tools/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            heading_level: 2
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Using wgshade:
      - Command line and Python API: usage.md
      - "The render API: meshes and cameras": render-api.md
      - Scene format: scene-format.md
      - Testing shaders in CI: testing.md
      - Hot reload: watch.md
      - Frames, batches and Dask: frames.md
      - Shapes and materials: shapes.md
  - Proof and accuracy:
      - Accuracy: accuracy.md
      - The error budget: error-budget.md
      - The stability catalogue: stability/stability.md
      - Leave out what a scene does not need: specialization.md
  - Performance:
      - Results: performance.md
      - Measurements and experiments: performance-log.md
  - Where it runs: where-it-runs.md
  - API reference: api.md
  - Architecture: architecture.md
  - Changelog: changelog.md
