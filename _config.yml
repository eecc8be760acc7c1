# Jupyter Book 1.x configuration for attainment-lite.
title: "attainment-lite"
author: "The attainment-lite authors"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [".venv", ".pytest_cache", ".hypothesis", ".ci", ".git", ".gl", ".whl", "_build", "**.ipynb_checkpoints", "tests", "data", "README.md", "benchmarks", "attainment_lite", "_vendor"]

execute:
  # Every chapter is executed on every build; a failing cell fails the build
  # (allow_errors false + nb_execution_raise_on_error below).
  execute_notebooks: force
  # The heaviest chapter (full-size sweeps and training) fits in 30 minutes.
  timeout: 1800
  allow_errors: false
  stderr_output: show

parse:
  myst_enable_extensions: [dollarmath, amsmath, colon_fence, deflist, substitution]

bibtex_bibfiles:
  - references.bib

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true

sphinx:
  extra_extensions:
    - attainment_lite.booktools.sphinx_ext
  config:
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    bibtex_reference_style: author_year
    # MathJax is served from the book itself (see `make vendor`), so the pages
    # work offline and in a classroom without network access.
    mathjax_path: mathjax/tex-chtml.js
    html_static_path: ["_vendor"]
    suppress_warnings: []
    # Widgets need a kernel: the HTML book shows the static PNG that each widget
    # output carries, and loads no widget JavaScript from a CDN.
    nb_ipywidgets_js: {}
    nb_mime_priority_overrides:
      - ["html", "application/vnd.jupyter.widget-view+json", null]
