"""Statistics and figures for the book: learning curves over seeds and honest comparisons.

Each run contributes one number per metric (seeds are the unit of replication, never
evaluation episodes). The study's comparisons follow its plan (book/05_plan.md): IQMs with
stratified or paired bootstrap intervals, the probability of improvement, performance
profiles, Holm's correction and the smallest detectable effect, computed in
``eecl_lite.seed_statistics`` (re-exported here for the chapters) and put into verdicts by
``paired_verdict`` and ``holm_family``. The quick profile (the cheap one the library keeps) uses
``compare``: the difference of means with a bootstrap 95% interval and Welch's t-test; with three
seeds an interval is wide, and the verdict says "no detectable difference" unless the interval
excludes zero and Welch's p is below 0.05.

The layer is split by concern: ``metrics`` (pure numbers from logs), ``comparisons`` (a against
b, and verdicts), ``figures`` (one palette, one label per run), ``replays`` (policies rolling
out) and ``pages`` (page assembly); the chapters import from here.
"""

from __future__ import annotations

from eecl_lite.report.comparisons import (CLAIM, DIRECTION, EXTENSION_WHAT, NOVEL_EVERYWHERE, PRIMARY_PAIRS, PrimaryComparison, Verdict, compare,
                                          extension_comparison, few_pairs_caution, holm_family, interval_side, paired_t_p, paired_verdict,
                                          primary_comparison, scores_by_seed, verdict)
from eecl_lite.report.figures import (COLORS, KNOB_SYMBOLS, LABELS, knob_text, plot_curves, plot_knob, plot_mechanism, plot_overlaid,
                                      plot_paired_differences, run_color, run_kind, run_label)
from eecl_lite.report.metrics import (BONUS_COLUMNS, HELD_STEPS, SAC_ANCHOR, bonus_paid_by, bonus_per_run, bonus_use, common_steps, held_success,
                                      mechanism_summary, novel_per_window, novel_rate, per_run, step_weighted_mean, steps_to, summary_table)
from eecl_lite.report.pages import (KnobStudy, ablation_family, knob_runs, knob_study, page_note, q_against_return, secondary_family, source,
                                    tests_text)
from eecl_lite.report.replays import REPLAY_EVERY, replay_match, replay_median_episode, show_replay
from eecl_lite.seed_statistics import (holm, iqm, iqm_difference, min_detectable_effect, paired_min_detectable_effect, performance_profile,
                                       probability_of_improvement, seeds_needed)

__all__ = [
    "iqm", "iqm_difference", "probability_of_improvement", "performance_profile", "min_detectable_effect", "paired_min_detectable_effect",
    "seeds_needed", "holm", "HELD_STEPS", "SAC_ANCHOR", "held_success", "per_run", "steps_to", "step_weighted_mean", "novel_per_window",
    "novel_rate", "BONUS_COLUMNS", "bonus_paid_by", "bonus_per_run", "bonus_use", "common_steps", "summary_table", "mechanism_summary", "compare", "verdict",
    "interval_side", "paired_verdict", "paired_t_p", "few_pairs_caution", "NOVEL_EVERYWHERE", "PRIMARY_PAIRS", "CLAIM", "Verdict",
    "DIRECTION", "PrimaryComparison", "primary_comparison", "scores_by_seed", "EXTENSION_WHAT", "extension_comparison", "holm_family", "plot_curves",
    "plot_overlaid", "plot_paired_differences", "plot_mechanism", "plot_knob", "LABELS", "COLORS", "run_kind", "run_color", "KNOB_SYMBOLS",
    "knob_text", "run_label", "REPLAY_EVERY", "replay_median_episode", "replay_match", "show_replay", "source", "KnobStudy", "knob_runs",
    "knob_study", "ablation_family", "tests_text", "secondary_family", "page_note", "q_against_return"
]  # fmt: skip
