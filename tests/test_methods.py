"""Methods as registered objects, one transition for the loop and the rebuild, and RND through both."""

import ast
import json
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import eecl_lite
from eecl_lite import RND, RunConfig, method, portable
from eecl_lite.checkpoints import checkpoint_dir
from eecl_lite.methods import rnd as rnd_method
from eecl_lite.train import train
from eecl_lite.transition import Transition
from eecl_lite.wrappers import NoveltyBonus

PACKAGE = Path(eecl_lite.__file__).parent
#: Where the study's arms are chosen by name (its design and its pages): "TD3 against TD3+EECL" is
#: what they compute. Everywhere else a method is only ever asked for its registry entry.
STUDY_MODULES = {"experiments.py", "paper_setting.py", "answer.py", "effects.py", "replay.py", "report/comparisons.py", "report/figures.py",
                 "report/pages.py"}


def pendulum(method_name="td3", **changes):
    base = RunConfig(env="Pendulum-v1", method=method_name, seed=0, total_steps=800, eval_every=400, eval_episodes=2, checkpoint_every=200)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, **changes)


# -- the registry --------------------------------------------------------------------------------
def _method_comparisons(path: Path) -> list[str]:
    """``x.method == "eecl"``, ``method in ("td3", ...)`` and the like: a branch on a method's name."""
    names, found = set(method.names()), []

    def names_a_method(node: ast.AST) -> bool:
        return (isinstance(node, ast.Attribute) and node.attr == "method") or (isinstance(node, ast.Name) and node.id == "method") or (
            isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) and node.slice.value == "method")  # fmt: skip

    def literals(node: ast.AST) -> set[str]:
        items = node.elts if isinstance(node, (ast.Tuple, ast.List, ast.Set)) else [node]
        return {e.value for e in items if isinstance(e, ast.Constant) and isinstance(e.value, str)}

    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(names_a_method(s) for s in sides) and any(literals(s) & names for s in sides):
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: {ast.unparse(node)}")
    return found


def test_no_module_outside_a_methods_own_file_branches_on_its_name():
    files = [p for p in PACKAGE.rglob("*.py") if p.parent.name != "methods" and p.relative_to(PACKAGE).as_posix() not in STUDY_MODULES]
    assert len(files) > 20
    assert [hit for f in files for hit in _method_comparisons(f)] == []


def test_the_scan_finds_a_branch_on_a_method_name(tmp_path):
    probe = PACKAGE / "_probe_for_the_scan.py"  # inside the package, so the scan's paths work
    try:
        probe.write_text('def f(config):\n    return 1 if config.method == "rnd" else 2\n')
        assert len(_method_comparisons(probe)) == 1
    finally:
        probe.unlink()


def test_every_method_is_registered_once_with_a_label_and_builds_modules():
    assert set(method.names()) == {"td3", "eecl", "eecl-authors-code", "decay-only", "rnd"}
    for entry in method.registered():
        assert entry.label and entry.scores in ("s", "s'")
        assert isinstance(entry.build(RunConfig(method=entry.name), 4), list)
    with pytest.raises(ValueError, match="registered twice"):
        method.register(method.get("td3"))
    with pytest.raises(KeyError, match="registered: td3"):
        method.get("nope")


def test_an_unknown_method_is_a_config_error_naming_the_registered_ones():
    with pytest.raises(eecl_lite.ConfigError, match="method must be one of td3, eecl, .*rnd"):
        RunConfig(method="nope")


def test_a_methods_identity_holds_only_the_fields_it_reads_and_its_own_options():
    rnd = RunConfig(method="rnd")
    assert "eecl" not in rnd.identity()  # EECL's knobs do not name an RND run...
    assert rnd.run_id() == rnd.replace(threshold=0.5, reward_decay=0.9).run_id()
    assert rnd.identity()["added"]["rnd"] == json.loads(json.dumps(rnd_method.OPTIONS))  # ...its own options do
    assert RunConfig.from_dict(json.loads(json.dumps(rnd.to_dict()))).run_id() == rnd.run_id()
    decay = RunConfig(method="decay-only")
    assert set(decay.identity()["eecl"]) == {"max_exploration_reward", "reward_decay"}


def test_a_change_of_rnds_fixed_options_names_new_runs(monkeypatch):
    before = RunConfig(method="rnd").run_id()
    monkeypatch.setitem(rnd_method.OPTIONS, "scale", 0.2)
    assert RunConfig(method="rnd").run_id() != before


# -- one transition ---------------------------------------------------------------------------------
def test_only_the_transition_steps_the_training_env_and_stores_transitions():
    """The loop and the portable rebuild must fill the buffer alike: the one ``buffer.add`` of the
    package is the transition's, and both of them build a ``Transition``."""
    adds = {p.name for p in PACKAGE.rglob("*.py") if ".buffer.add(" in p.read_text() or "buffer.add(" in p.read_text()}
    assert adds == {"transition.py"}
    for name in ("train.py", "portable.py"):
        assert "Transition(" in (PACKAGE / name).read_text()


def test_the_loop_and_the_rebuild_call_the_one_transition_once_per_step(tmp_path, monkeypatch):
    calls = []
    real = Transition.__call__

    def counted(self, obs, action, t, *args, **kwargs):
        calls.append(t)
        return real(self, obs, action, t, *args, **kwargs)

    monkeypatch.setattr(Transition, "__call__", counted)
    config = pendulum("eecl", total_steps=1000, eval_every=200)
    store = tmp_path / "store"
    train(config, store, stop_at=600)
    assert calls == list(range(600))
    assert [s for _, s, _ in portable.pack_store(store)[0]] == [600]
    shutil.rmtree(checkpoint_dir(store, config.run_id()))  # a new machine: no checkpoint here
    calls.clear()
    train(config, store)
    assert calls == list(range(600)) + list(range(600, 1000))  # the rebuild's 600, then the loop's


# -- RND -------------------------------------------------------------------------------------------
def test_rnd_works_on_defaults_and_leaves_torchs_random_state_alone():
    state = torch.get_rng_state()
    module = RND(3)
    assert torch.equal(torch.get_rng_state(), state)
    r = [module.bonus(np.array([0.1, -0.2, 0.3])) for _ in range(3)]
    assert all(np.isfinite(r)) and module.n_novel == 0
    with pytest.raises(ValueError, match="shape"):
        module.bonus(np.zeros(4))


def test_rnds_bonus_of_a_state_falls_as_its_predictor_learns_it_and_stays_high_for_a_new_one():
    rng = np.random.default_rng(0)
    module = RND(4, seed=1)
    seen = rng.normal(size=(256, 4))
    for s in seen:
        module.bonus(s)  # the running statistics see the states
    error = lambda states: module._errors(states).mean()  # noqa: E731
    before = error(seen)
    for _ in range(300):
        module.update(seen[rng.integers(0, len(seen), 64)])
    assert error(seen) < 0.2 * before
    assert error(seen + 4.0) > 3 * error(seen)  # far from what it learned: still poorly predicted


def test_rnd_saves_and_restores_exactly():
    rng = np.random.default_rng(0)
    a, b = RND(3, seed=2), RND(3, seed=5)
    for _ in range(50):
        a.bonus(rng.normal(size=3))
        a.update(rng.normal(size=(8, 3)))
    b.load_state_dict(a.state_dict())
    stream = rng.normal(size=(20, 3))
    out_a, out_b = [], []
    for m, out in ((a, out_a), (b, out_b)):
        for s in stream:
            out.append(m.bonus(s))
            m.update(stream[:4])
    assert out_a == out_b
    with pytest.raises(ValueError, match="state_dim=4"):
        RND(4).load_state_dict(a.state_dict())


def test_sb3_td3_trains_with_rnd_through_the_wrapper_unchanged():
    from stable_baselines3 import TD3

    module = RND(3)
    env = NoveltyBonus(gym.make("Pendulum-v1"), module)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)  # seeded resets restore a fresh RND, so they are reproducible
    before = {k: v.clone() for k, v in module.predictor.state_dict().items()}
    model = TD3("MlpPolicy", env, learning_starts=50, batch_size=32, policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu")
    model.learn(300)
    assert any(not torch.equal(before[k], v) for k, v in module.predictor.state_dict().items())  # the wrapper trained it
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert info["bonus"] > 0 and reward == pytest.approx(info["env_reward"] + info["bonus"]) and not info["novel"]


def test_an_rnd_run_stores_the_reward_plus_its_bonus_and_logs_it_apart(tmp_path):
    rnd, td3 = (pd.read_csv(train(pendulum(m), tmp_path / m) / "episodes.csv") for m in ("rnd", "td3"))
    assert rnd["env_return"][0] == td3["env_return"][0]  # the warm-up acts alike
    assert (rnd["bonus_sum"] > 0).all() and (td3["bonus_sum"] == 0).all()
    assert (rnd["n_novel"] == 0).all()


def test_an_rnd_run_is_not_packed_since_replaying_actions_cannot_rebuild_a_learned_bonus(tmp_path):
    store = tmp_path / "store"
    folder = train(pendulum("rnd", total_steps=1000), store, stop_at=400)
    written, problems = portable.pack_store(store)
    assert written == [] and len(problems) == 1 and "bonus learns" in problems[0]
    assert not portable.exists(folder)


def test_rnd_is_labelled_by_its_registry_entry():
    from eecl_lite.report import COLORS, LABELS, run_label

    assert set(LABELS) == set(method.names()) and set(LABELS) <= set(COLORS)  # every registered method has its label and colour
    assert LABELS["rnd"] == "TD3+RND" == run_label(RunConfig(method="rnd").replace(threshold=0.5))
    assert run_label(RunConfig(method="eecl").replace(threshold=0.5)) == "TD3+EECL (paper), ε = 0.5"


def test_the_exploratory_comparisons_runs_are_pinned_before_they_train():
    """TD3+RND and TD3 with exploration noise 0.2, seeds 0-2 to 100k on the study's Lift (issue 43):
    their ids fix RND's options and the study's settings before the first of them starts."""
    from eecl_lite.experiments import exploration_runs

    runs = exploration_runs("study")
    assert [c.run_id() for c in runs] == ["Lift-rnd-s0-45202ef76a", "Lift-rnd-s1-70ddc1d159", "Lift-rnd-s2-155a3bb082",
                                          "Lift-td3-s0-2df95c794c", "Lift-td3-s1-67b5bb13f7", "Lift-td3-s2-aebf16c9cb"]  # fmt: skip
    assert {c.total_steps for c in runs} == {100_000} and [c.td3.expl_noise for c in runs] == [0.1] * 3 + [0.2] * 3


def test_the_exploratory_page_reads_td3_and_eecl_from_the_study_and_the_new_arms_from_their_own_store():
    """The page's four arms: the study's primary TD3 and TD3+EECL runs of seeds 0-2 (their first
    100k are the comparison's), and the two new arms, which live in data/exploration so that no
    study page ever reads them; each arm has its own colour and a label that says what it is."""
    from eecl_lite.experiments import EXPLORATION_STORES, STORES, exploration_arms, exploration_runs, primary_runs
    from eecl_lite.report import COLORS, run_kind, run_label

    arms = exploration_arms("study")
    study = {c.run_id() for c in primary_runs("study", STORES["study"])}
    assert [c.seed for c in arms["td3"]] == [c.seed for c in arms["eecl"]] == [0, 1, 2]
    assert {c.run_id() for c in arms["td3"] + arms["eecl"]} <= study
    assert arms["rnd"] + arms["td3-noise"] == exploration_runs("study")
    assert EXPLORATION_STORES["study"] != STORES["study"] and EXPLORATION_STORES["study"].name == "exploration"
    assert {run_kind(c) for k in arms for c in arms[k]} == set(arms) and set(arms) <= set(COLORS)
    assert run_label(arms["td3-noise"][0]) == "TD3, σ = 0.2" and run_label(arms["td3"][0]) == "TD3"


def test_every_run_file_name_is_typed_in_run_folder_alone():
    """A run folder's files are named once (``eecl_lite.run_folder``): a second spelling elsewhere
    is how a renamed file leaves a reader looking at the old name."""
    from eecl_lite import run_folder as rf

    names = {v for k, v in vars(rf).items() if k.isupper() and isinstance(v, str) and "." in v}
    assert {"config.json", "policy.npz", "final_eval.csv", "replay.json", "failed.previous.json"} <= names
    found = [f"{p.relative_to(PACKAGE)}:{node.lineno}: {node.value}" for p in PACKAGE.rglob("*.py") if p.name != "run_folder.py"
             for node in ast.walk(ast.parse(p.read_text())) if isinstance(node, ast.Constant) and node.value in names]  # fmt: skip
    assert found == []


def test_every_seeded_reset_of_the_wrapper_restores_the_rnd_it_was_given():
    """Even an RND that has learned already (its optimiser holds moments): each seeded reset
    starts from the state the wrapper was built with, not from what the last episode left."""
    module = RND(3)
    for s in np.random.default_rng(0).normal(size=(20, 3)):
        module.bonus(s)
        module.update(s[None])
    env = NoveltyBonus(gym.make("Pendulum-v1"), module)

    def episode():
        env.reset(seed=0)
        env.action_space.seed(0)
        return [env.step(env.action_space.sample())[4]["bonus"] for _ in range(30)]

    assert episode() == episode() == episode()
