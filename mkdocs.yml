site_name: ogdenfit
site_description: >-
  Calibrate hyperelastic laws for inflatable rubber chambers and predict chains of bistable
  chambers driven by one pump.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  /_ext/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: false
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/_ext/namespace_subpackages.py:NamespaceSubpackages
              - docs/_ext/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_object_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            heading_level: 2
            show_if_no_docstring: false

nav:
  - Home: index.md
  - API reference:
      - api/index.md
      - api/laws.md
      - api/chamber.md
      - api/data.md
      - api/model.md
      - api/fitting.md
      - api/sampling.md
      - api/integrate.md
      - api/simulation.md
      - api/pipeline.md
      - api/report.md
      - api/cli.md
      - api/core.md
