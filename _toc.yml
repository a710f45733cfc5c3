# The chapters, in reading order. Sources: book/chapters/<name>.md (MyST notebooks);
# `make book` executes each into book/<name>.ipynb, which is what is listed here.
format: jb-book
root: book/01_intro
chapters:
  - file: book/02_td3
  - file: book/03_eecl
  - file: book/plan
  - file: book/04_comparison
  - file: book/11_study
  - file: book/plan_paper_setting
  - file: book/12_paper_setting
  - file: book/05_ablation_threshold
  - file: book/06_ablation_scale
  - file: book/07_ablation_decay
  - file: book/08_paper_vs_code
  - file: book/09_performance
  - file: book/10_reproducing
  - file: book/references
