# The chapters, in reading order; file names carry that order. Sources: book/chapters/<name>.md
# (MyST notebooks); `make book` executes each into book/<name>.ipynb, which is what is listed
# here. The two plans (book/05_plan.md, book/08_plan_paper_setting.md) and the back matter are
# plain pages.
format: jb-book
root: book/01_intro
chapters:
  - file: book/02_td3
  - file: book/03_eecl
  - file: book/04_paper_vs_code
  - file: book/05_plan
  - file: book/06_comparison
  - file: book/07_claims
  - file: book/08_plan_paper_setting
  - file: book/09_paper_setting
  - file: book/10_ablation_threshold
  - file: book/11_ablation_scale
  - file: book/12_ablation_decay
  - file: book/13_exploration
  - file: book/14_performance
  - file: book/15_reproducing
  - file: book/16_glossary
  - file: book/17_references
