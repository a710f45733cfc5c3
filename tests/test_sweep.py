"""Sweeps over many sittings: milestones, a clean pause, a status view, one BLAS thread."""

import json
import subprocess
import sys
import time

import pytest

from eecl_lite import RunConfig
from eecl_lite.experiments import all_runs
from eecl_lite.store import ensure, is_done, progress
from eecl_lite.sweep import status, sweep
from eecl_lite.train import train
from tests.conftest import checkpoint_files


def pendulum(seed=0):
    base = RunConfig(env="Pendulum-v1", method="eecl", seed=seed, total_steps=800, eval_every=200, eval_episodes=1, checkpoint_every=400)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000)


def test_milestone_brings_every_run_to_its_step_and_no_further(tmp_path):
    runs = [pendulum(0), pendulum(1)]
    ensure(runs, tmp_path, workers=2, stop_at=400)
    assert [progress(c, tmp_path) for c in runs] == [400, 400] and not any(is_done(c, tmp_path) for c in runs)
    assert [s["state"] for s in status(runs, tmp_path)] == ["paused", "paused"]


def test_sweep_through_a_milestone_gives_the_uninterrupted_logs(tmp_path):
    runs = [pendulum(0), pendulum(1)]
    assert sweep(runs, tmp_path / "swept", workers=2, milestone=400) == 0
    for c in runs:
        a, b = tmp_path / "swept" / c.run_id(), train(c, tmp_path / "direct")
        for name in ("evals.csv", "episodes.csv", "eval_episodes.csv"):
            assert (a / name).read_bytes() == (b / name).read_bytes()
    assert [s["state"] for s in status(runs, tmp_path / "swept")] == ["done", "done"]


def test_runs_without_their_checkpoints_stop_the_sweep_until_it_is_told_to_restart_them(tmp_path, capsys):
    from eecl_lite.checkpoints import checkpoint_dir, discard
    from eecl_lite.sweep import EXIT_ORPHANS

    runs, store = [pendulum(0), pendulum(1)], tmp_path / "store"
    ensure(runs, store, workers=2, stop_at=600)
    lost = store / runs[0].run_id()
    before = (lost / "evals.csv").read_bytes()
    discard(checkpoint_dir(store, runs[0].run_id()))  # as on a new machine: the logs came with git, the checkpoint did not
    assert [s["state"] for s in status(runs, store)] == ["orphaned", "paused"]
    assert sweep(runs, store, workers=2) == EXIT_ORPHANS
    said = capsys.readouterr().out
    assert runs[0].run_id() in said and "step 600" in said and "--restart" in said and runs[1].run_id() not in said
    assert [progress(c, store) for c in runs] == [600, 600] and (lost / "evals.csv").read_bytes() == before  # nothing trained
    assert sweep(runs, store, workers=2, restart=True) == 0
    assert all(is_done(c, store) for c in runs) and not (store / runs[1].run_id() / "before-restart").exists()
    assert (lost / "before-restart" / "evals.csv").read_bytes() == before
    assert (lost / "evals.csv").read_bytes().startswith(before)  # retrained from step 0 to the same numbers
    from eecl_lite.store import restarts

    check = restarts(store)
    assert check[["run_id", "old_step", "new_step", "compared_to_step"]].values.tolist() == [[runs[0].run_id(), 600, 800, 600]]
    assert check["identical"].tolist() == [True]
    old = (lost / "before-restart" / "episodes.csv").read_text()
    (lost / "before-restart" / "episodes.csv").write_text(old.replace("\n2,", "\n2,9", 1))  # one digit of the old logs changed
    assert restarts(store)["differs"].tolist() == [["episodes.csv"]] and restarts(store)["identical"].tolist() == [False]


def test_pause_stops_the_smoke_study_at_checkpoints_and_the_status_shows_it(tmp_path):
    store = tmp_path / "store"
    cmd = [sys.executable, "-m", "eecl_lite.experiments", "study-smoke", "--store", str(store), "--workers", "1"]
    sweep_proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    first = all_runs("study-smoke")[0]
    deadline = time.time() + 300
    while not checkpoint_files(store, first.run_id()):
        assert sweep_proc.poll() is None and time.time() < deadline
        time.sleep(0.2)
    paused = subprocess.run(cmd[:4] + ["--store", str(store), "--pause"], capture_output=True, text=True, timeout=300)
    assert paused.returncode == 0 and "paused: no run is training" in paused.stdout
    assert sweep_proc.wait(timeout=60) == 0 and "paused" in sweep_proc.stdout.read()
    shown = subprocess.run(cmd[:4] + ["--store", str(store), "--status"], capture_output=True, text=True, timeout=60)
    lines = shown.stdout.splitlines()
    assert lines[0].startswith("paused") and first.run_id() in lines[0]
    summary = next(line for line in lines if " not started of " in line)
    assert "0 running" in summary and "not started" in lines[lines.index(summary) - 1]
    gates = lines[lines.index(summary) + 1 :]  # the gate at the milestone, and after a failure there the one at the pilot's budget
    assert gates and gates[0].startswith("Learning gate at 200 steps")
    assert len(gates) == (2 if "not passed" in gates[0] else 1) and all(g.startswith("Learning gate at") for g in gates)
    assert progress(first, store) >= 100 and not is_done(first, store)


def test_learning_gate_follows_the_plan(monkeypatch):
    """Both TD3 pilot seeds need the bar at the gate's step; one seed below it decides a failure."""
    import pandas as pd

    from eecl_lite import experiments

    def gate_with(scores):
        rows = [{"seed": s, "step": 200, "return_mean": v} for s, v in scores.items() if v is not None]
        monkeypatch.setattr(experiments, "load_evals", lambda *a, **k: pd.DataFrame(rows, columns=["seed", "step", "return_mean"]))
        monkeypatch.setattr(experiments, "progress", lambda *a: 200)
        return experiments.learning_gate("study-smoke", "unused")

    assert gate_with({0: 100.0, 1: 250.0}).verdict == "passed"
    assert gate_with({0: 99.9, 1: 250.0}).verdict == "failed"
    assert gate_with({0: 120.0, 1: None}).verdict == "undecided"
    failed_early = gate_with({0: 84.2, 1: None})
    assert failed_early.verdict == "failed" and "not passed" in failed_early.sentence() and "not there yet" in failed_early.sentence()


def test_failed_gates_train_only_what_the_plan_releases(tmp_path):
    """End to end on the smoke study, where a smoke-sized TD3 learns nothing: the pilot to the
    milestone, the gate (failed), the pilot alone to its full budget, the second gate (failed),
    then amendment 1's primary runs (td3 and eecl, seed 2, at the pilot's budget) and nothing else."""
    from eecl_lite.experiments import learning_gate, long_study_runs, pilot_budget, study_runs, study_sweep

    store = tmp_path / "store"
    assert study_sweep("study-smoke", store, workers=2) == 0
    assert learning_gate("study-smoke", store).verdict == "failed"
    assert learning_gate("study-smoke", store, pilot_budget("study-smoke")).verdict == "failed"
    released = long_study_runs("study-smoke", second_gate_passed=False)
    assert [(c.method, c.seed) for g, c in released if g == "primary"] == [("td3", 2), ("eecl", 2)]
    trained = {c.run_id() for _, c in released}
    defined = {c.run_id(): (g, c) for g, c in study_runs("study-smoke") + long_study_runs("study-smoke")}
    for run_id, (group, c) in defined.items():
        assert (store / run_id / "policy-200.npz").exists() == (group == "pilot")  # the milestone's policy, for videos
        assert is_done(c, store) == (run_id in trained), (group, run_id)
        if run_id not in trained:
            assert progress(c, store) == 0


@pytest.mark.parametrize("second", ["passed", "failed", "undecided"])
def test_after_two_gates_the_sweep_follows_the_plans_amendment(monkeypatch, second):
    """Gate failed at 200k: the pilot alone, 100k at a time, to 500k. Then, group after group and
    each seed by seed: td3/eecl seeds 2-4 at 500k unless the second gate is undecided, and the
    ablations, the rest of the headline (amendment 3's order) and then the seeds amendment 2's
    rule adds only if it passed."""
    from eecl_lite import experiments, sweep as sweep_module

    calls = []
    monkeypatch.setattr(sweep_module, "sweep", lambda runs, store, until=None, milestone=None, **k: calls.append((runs, until, milestone, k)) or 0)
    monkeypatch.setattr(sweep_module, "is_paused", lambda store: False)
    monkeypatch.setattr(experiments, "_keep_milestone_policies", lambda *a: True)
    monkeypatch.setattr(experiments, "learning_gate", lambda profile, store, step=None: experiments.Gate(step or 200_000, "failed" if (step or 200_000) == 200_000 else second, {}))
    counted = []  # amendment 2's seed rule, taken only after every other run (here: it adds seeds 5 and 6)
    monkeypatch.setattr(experiments, "seed_count", lambda profile, store: counted.append(len(calls)) or experiments.SeedCount(500_000, {}, 7, (5, 6), 30.0, 100.0))
    assert experiments.study_sweep("study", "unused", retry_failed=True) == 0
    pilot = {c.run_id() for g, c in experiments.study_runs() if g == "pilot"}
    strides = [200_000, 300_000, 400_000, 500_000]
    assert [u for _, u, _, _ in calls[:4]] == strides and all({c.run_id() for c in r} == pilot for r, _, _, _ in calls[:4])
    later = calls[4:]
    if second == "undecided":
        assert later == []
        return
    assert all(u is None and m is None and k["retry_failed"] for _, u, m, k in later)  # no milestone; failed new runs retried
    primary = later[0][0]
    assert [(c.method, c.seed, c.total_steps, c.eecl.standardize) for c in primary] == [(m, s, 500_000, False) for s in (2, 3, 4) for m in ("td3", "eecl")]
    if second == "failed":
        assert len(later) == 1 and counted == []
        return
    ablations, headline, extension = later[1][0], later[2][0], later[3][0]  # amendment 3: ablations first
    assert counted == [4 + 3] and len(later) == 4 and len(headline) == 13 and all(c.total_steps == 500_000 for c in headline)
    assert [(c.method, c.seed, c.total_steps) for c in extension] == [(m, s, 500_000) for s in (5, 6) for m in ("td3", "eecl")]
    assert [c.seed for c in headline] == sorted(c.seed for c in headline)  # seed by seed
    assert [c.run_id() for c in ablations] == [c.run_id() for g, c in experiments.study_runs() if g == "ablation"]
    assert not ({c.run_id() for r in (primary, headline, ablations, extension) for c in r} & pilot)


def test_workers_below_one_are_refused():
    out = subprocess.run([sys.executable, "-m", "eecl_lite.experiments", "smoke", "--workers", "0"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--workers must be >= 1" in out.stderr and "Traceback" not in out.stderr
    with pytest.raises(ValueError, match="workers"):
        ensure([pendulum()], "unused", workers=0)


def test_training_process_runs_one_blas_and_one_torch_thread(tmp_path):
    """Asserted from inside the process: config.json records the thread pools in effect."""
    config = pendulum().replace(total_steps=200, eval_every=200)
    subprocess.run([sys.executable, "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(tmp_path), "--no-progress"],
                   check=True, capture_output=True, timeout=300)  # fmt: skip
    prov = json.loads((tmp_path / config.run_id() / "config.json").read_text())["provenance"]
    assert prov["torch_threads"] == 1
    blas = [p for p in prov["thread_pools"] if p.startswith(("openblas", "mkl", "blis"))]
    assert blas and all(p.endswith(":1") for p in blas), prov["thread_pools"]


def test_in_process_training_after_numpy_is_loaded_also_runs_one_blas_thread(tmp_path):
    import numpy  # noqa: F401  (a notebook has loaded numpy long before it trains)

    folder = train(pendulum().replace(total_steps=200, eval_every=200), tmp_path)
    pools = json.loads((folder / "config.json").read_text())["provenance"]["thread_pools"]
    assert any(p.startswith("openblas") for p in pools) and all(p.endswith(":1") for p in pools if p.startswith("openblas")), pools


def test_a_pause_between_the_pilots_strides_ends_the_study_sweep_there(monkeypatch):
    """A pause requested while the pilot moves towards 500k stops the study at that stride: no
    later stride, no gate at the pilot's budget, nothing of amendment 1's runs."""
    from eecl_lite import experiments, sweep as sweep_module

    calls = []
    monkeypatch.setattr(sweep_module, "sweep", lambda runs, store, until=None, **k: calls.append(until) or 0)
    monkeypatch.setattr(sweep_module, "is_paused", lambda store: len(calls) >= 2)  # paused during the 300k stride
    monkeypatch.setattr(experiments, "_keep_milestone_policies", lambda *a: True)
    gates = []
    monkeypatch.setattr(experiments, "learning_gate", lambda profile, store, step=None: gates.append(step) or experiments.Gate(200_000, "failed", {}))
    assert experiments.study_sweep("study", "unused") == 0
    assert calls == [200_000, 300_000] and gates == [200_000]


@pytest.mark.parametrize("orphans_in", ["pilot stride", "primary group"])
def test_orphaned_runs_end_the_study_sweep_where_they_are_met(monkeypatch, orphans_in):
    """A sweep that finds orphaned runs returns EXIT_ORPHANS: the study stops there and nothing
    later in the plan's order is trained around them."""
    from eecl_lite import experiments, sweep as sweep_module

    calls = []

    def fake_sweep(runs, store, until=None, **k):
        calls.append(until)
        stuck = until == 300_000 if orphans_in == "pilot stride" else len(calls) == 5  # 200k, 300k, 400k, 500k, then the primary group
        return sweep_module.EXIT_ORPHANS if stuck else 0

    monkeypatch.setattr(sweep_module, "sweep", fake_sweep)
    monkeypatch.setattr(sweep_module, "is_paused", lambda store: False)
    monkeypatch.setattr(experiments, "_keep_milestone_policies", lambda *a: True)
    monkeypatch.setattr(experiments, "learning_gate", lambda profile, store, step=None: experiments.Gate(step or 200_000, "failed" if step == 200_000 else "passed", {}))
    assert experiments.study_sweep("study", "unused") == sweep_module.EXIT_ORPHANS
    assert calls == ([200_000, 300_000] if orphans_in == "pilot stride" else [200_000, 300_000, 400_000, 500_000, None])


def test_a_failed_run_is_not_orphaned_and_a_retry_keeps_its_logs_aside(tmp_path):
    from eecl_lite.checkpoints import checkpoint_dir, discard
    from eecl_lite.sweep import orphaned_at

    config, store = pendulum(0), tmp_path / "store"
    folder = train(config, store, stop_at=600)
    before = (folder / "evals.csv").read_bytes()
    (folder / "failed.json").write_text("{}")  # as a diverged run leaves it, committed
    discard(checkpoint_dir(store, config.run_id()))  # a new machine
    assert orphaned_at(config, store) == 0 and status([config], store)[0]["state"] == "failed"
    assert sweep([config], store, workers=1) == 0 and not is_done(config, store)  # failed runs wait for --retry-failed
    assert sweep([config], store, workers=1, retry_failed=True) == 0 and is_done(config, store)
    assert (folder / "before-restart" / "evals.csv").read_bytes() == before
