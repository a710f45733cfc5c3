"""The benchmark scripts' bookkeeping (their timings are measured by `make bench`, never in tests)."""

import json

import pandas as pd
import pytest

from eecl_lite.experiments import benchmark_script

XEON_BEFORE_CPU_TYPE = {"machine": "Linux x86_64, Intel(R) Xeon(R) Processor, 2 cores", "step": 428_500}  # no cpu_type field yet
XEON = {"cpu_type": "x86_64, Intel(R) Xeon(R) Processor", "step": 500_000}
EPYC = {"cpu_type": "x86_64, AMD EPYC", "step": 139_500}


def test_late_training_keeps_one_measurement_per_cpu_type():
    late = benchmark_script("late_training")
    assert late.merged([XEON_BEFORE_CPU_TYPE], EPYC) == [EPYC, XEON_BEFORE_CPU_TYPE]  # another type: both kept, by type
    assert late.merged([EPYC, XEON_BEFORE_CPU_TYPE], XEON) == [EPYC, XEON]  # the same type, named either way: replaced
    assert late.merged([EPYC, XEON], {**EPYC, "step": 200_000}) == [{**EPYC, "step": 200_000}, XEON]


def test_late_training_reads_its_older_single_measurement_files(tmp_path):
    late, targets = benchmark_script("late_training"), benchmark_script("targets")
    assert targets.late_measurements(tmp_path) == []
    (tmp_path / "late_training.json").write_text(json.dumps(XEON_BEFORE_CPU_TYPE))
    earlier = targets.late_measurements(tmp_path)
    assert earlier == [XEON_BEFORE_CPU_TYPE]
    pd.DataFrame({"figure": ["update, fresh agent"], "ms_per_update": [5.97], "rounds_ms": ["5.97"]}).to_csv(tmp_path / "late.csv", index=False)
    assert late.earlier_rows(tmp_path / "late.csv", earlier)["cpu_type"].tolist() == ["x86_64, Intel(R) Xeon(R) Processor"]


def test_the_targets_table_has_a_late_training_row_per_cpu_type(tmp_path):
    targets = benchmark_script("targets")
    ms = {"update, late agent": 10.9, "update, fresh agent": 5.97}
    both = [{**m, "machine": name, "median_ms": ms, "late_over_fresh": 1.82} for m, name in ((EPYC, "an EPYC"), (XEON, "a Xeon"))]
    (tmp_path / "late_training.json").write_text(json.dumps({"measurements": both}))
    rows = targets.table(tmp_path)
    assert [t for t in rows["target"] if "late in a study run" in t] == [
        f"one TD3 update late in a study run (step {m['step']:,}) against a fresh agent of the same shape, on {m['machine']}" for m in both]


def test_an_unknown_benchmark_script_is_named_with_the_ones_there_are():
    with pytest.raises(FileNotFoundError, match=r"no benchmark script 'target'.*late_training, .*targets"):
        benchmark_script("target")


def test_the_portable_checkpoint_benchmark_rebuilds_a_paused_run_to_the_same_checkpoint(tmp_path):
    """The benchmark's own check: the checkpoint rebuilt from a run's record equals the run's, every
    array and number of it (its timing is measured by `make bench`; only what it reports is checked)."""
    from eecl_lite import RunConfig
    from eecl_lite.checkpoints import checkpoint_dir
    from eecl_lite.train import train

    config = RunConfig(env="Pendulum-v1", method="eecl", total_steps=1000, eval_every=200, eval_episodes=1, checkpoint_every=200)
    config = config.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, state_sample_every=10)
    store = tmp_path / "store"
    train(config, store, stop_at=600)
    before = sorted(p.name for p in checkpoint_dir(store, config.run_id()).iterdir())
    out = tmp_path / "portable.json"
    summary = benchmark_script("portable_checkpoint").main(["--store", str(store), "--run", config.run_id(), "--out", str(out)])
    assert summary["identical"] and summary["differences"] == [] and summary["step"] == 600
    assert summary["rebuild_s"] > 0 and summary["size_ratio"] > 1
    assert json.loads(out.read_text()) == summary
    assert sorted(p.name for p in checkpoint_dir(store, config.run_id()).iterdir()) == before  # the run's own cache untouched


def test_the_portable_checkpoint_benchmark_names_a_run_with_no_checkpoint_here(tmp_path):
    with pytest.raises(SystemExit, match="no checkpoint of Lift-td3-s0-x"):
        benchmark_script("portable_checkpoint").main(["--store", str(tmp_path), "--run", "Lift-td3-s0-x",
                                                      "--out", str(tmp_path / "o.json")])
