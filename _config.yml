# Jupyter Book 1.x configuration. The chapters are executed by papermill first (see the
# Makefile); the book is built from those executed notebooks with execution off.
title: "eecl_lite: TD3 and EECL on Panda Lift"
author: The eecl_lite developers
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [".venv/*", ".venv-authors/*", "_build/*", ".pytest_cache/*", "**/.pytest_cache/*", "data/*", "benchmarks/*", "tests/*", "book/chapters/*", "book/_smoke/*", "**.ipynb_checkpoints"]

execute:
  execute_notebooks: "off"   # papermill already ran them against the run store
  timeout: 3600

parse:
  myst_enable_extensions: [dollarmath, amsmath, colon_fence, deflist]

html:
  use_issues_button: false
  use_repository_button: false
  use_download_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: ""
  binderhub_url: ""
  thebe: false

sphinx:
  config:
    # Math renders offline: Debian's MathJax 2 is copied into _static/mathjax by `make book`.
    mathjax_path: "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML"
    # MyST-NB marks notebook pages tex2jax_ignore and their math "math"; MathJax 2 needs telling.
    mathjax2_config:
      tex2jax:
        processClass: "math|output_area|tex2jax_process|mathjax_process"
        ignoreClass: "tex2jax_ignore|mathjax_ignore"
        inlineMath: [["\\(", "\\)"]]
        displayMath: [["\\[", "\\]"]]
        processEscapes: true
    html_show_copyright: false
    # Markdown printed by code cells is MyST too, so its $...$ math renders like the text's.
    nb_render_markdown_format: myst
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_merge_streams: true
