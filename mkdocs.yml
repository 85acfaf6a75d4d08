site_name: asyncmsn
site_description: Discrete-event, asynchronous simulator of mobile sensor networks deploying by Delaunay spring laws
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# Broken links and anchors fail `mkdocs build --strict`.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Configuration: configuration.md
  - Model:
      - Radio models: radio.md
      - World and obstacles: world.md
      - Controllers: controllers.md
      - Holds and stability: stability.md
      - Faults and testing: faults.md
  - Running:
      - Results and the verdict: verdict.md
      - Batches and Dask: batches.md
      - The paper's experiments: paper.md
  - Internals:
      - How it is built: design.md
      - Performance: performance.md
  - API reference: api.md

exclude_docs: |
  hooks.py
