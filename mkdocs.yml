# The documentation site: `make docs` builds it into site/ (--strict: a broken link, a
# missing page or a bad API reference fails the build), `make docs-serve` serves it on
# http://127.0.0.1:8000. The pages are the Markdown files of docs/.
#
# Adding a page: write docs/<topic>.md and add one line "- Title: <topic>.md" under the
# section of `nav` below where a reader would look for it. The strict build fails on a
# page that is in docs/ but not in the nav (validation.nav.omitted_files), so none is
# forgotten. Links between pages are relative file links, [text](other.md#anchor);
# anything outside docs/ is written as `code`, not linked (the site has only docs/).
site_name: orbitland_viz
site_description: >-
  Orbital stabilization of a VToL UAV landing on an oscillating platform: the paper's
  controller, simulation and a live dashboard
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    primary: indigo

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started:
      - Getting started: getting_started.md
      - Installing: installing.md
  - Using it:
      - The dashboard: dashboard.md
      - The command line: cli.md
      - Python API reference: api.md
      - Testing your own work: testing.md
      - Teaching with the presets: teaching.md
  - Beyond the paper:
      - Overview: extensions.md
      - Landing from anywhere (phase-locked): phase_locked.md
      - The lateral axis: lateral.md
      - Robustness: robustness.md
      - A drifting plate (estimation): estimation.md
      - Any periodic plate motion (harmonics): harmonics.md
      - A heaving, rolling, pitching deck: deck.md
      - Design maps: maps.md
  - Reference:
      - Benchmarks: benchmarks.md
      - Limits and safety: limits_and_safety.md
      - Errata of the paper: errata.md
  - Development:
      - Architecture of the loop: architecture.md
      - Tests of the project: development.md
      - Browser tests: browser_tests.md
      - Mutation testing: mutation_testing.md
