"""The EECL contract: the novelty rule, FIFO eviction and the decaying bonus, exactly."""

import numpy as np
import pytest

from eecl_lite import EECL
from eecl_lite.eecl import exact_distances


def brute_force_bonuses(states, threshold, r_max, decay, max_states):
    """The rule written as plainly as possible: a list memory and a linear scan."""
    memory, n, out = [], 0, []
    for s in states:
        novel = not memory or np.linalg.norm(np.array(memory) - s, axis=1).min() >= threshold
        if novel:
            if len(memory) == max_states:
                memory.pop(0)
            memory.append(np.asarray(s, dtype=np.float64))
            out.append(r_max * decay**n)
            n += 1
        else:
            out.append(0.0)
    return out, n, memory


def test_first_state_is_novel_and_earns_r_max():
    m = EECL(2, threshold=0.1, max_exploration_reward=0.75, reward_decay=0.997)
    assert m.bonus(np.zeros(2)) == 0.75
    assert m.n_novel == 1 and len(m) == 1


def test_threshold_boundary_is_inclusive():
    m = EECL(2, threshold=0.5)
    m.bonus(np.array([0.0, 0.0]))
    assert m.bonus(np.array([0.0, 0.5])) > 0  # distance exactly epsilon: novel (>=)
    assert m.bonus(np.array([0.0, 0.9999])) == 0.0  # 0.4999 from the second state: not novel
    assert m.n_novel == 2


def test_non_novel_state_earns_zero_and_is_not_stored():
    m = EECL(3, threshold=1.0)
    m.bonus(np.zeros(3))
    assert m.bonus(np.full(3, 0.1)) == 0.0
    assert len(m) == 1 and m.n_novel == 1


def test_bonus_decays_geometrically_with_novel_count():
    m = EECL(1, threshold=1.0, max_exploration_reward=2.0, reward_decay=0.5)
    got = [m.bonus(np.array([float(k)])) for k in range(5)]
    assert got == [2.0, 1.0, 0.5, 0.25, 0.125]


def test_fifo_eviction_drops_the_oldest_state():
    m = EECL(1, threshold=1.0, max_states=3)
    for k in range(4):  # 0, 1, 2, 3: the fourth insertion drops 0
        m.bonus(np.array([float(k)]))
    assert len(m) == 3
    np.testing.assert_array_equal(m.states[:, 0], [1.0, 2.0, 3.0])
    assert m.bonus(np.array([0.0])) > 0  # 0 was forgotten, so it is novel again
    np.testing.assert_array_equal(m.states[:, 0], [2.0, 3.0, 0.0])


def test_zero_threshold_makes_every_state_novel_even_repeats():
    m = EECL(2, threshold=0.0, max_states=5)
    assert all(m.bonus(np.ones(2)) > 0 for _ in range(7))
    assert len(m) == 5 and m.n_novel == 7


@pytest.mark.parametrize("dim,threshold,max_states", [(2, 0.3, 10), (5, 0.8, 50), (60, 2.5, 1000), (3, 0.05, 7)])
def test_bonus_sequence_matches_brute_force_on_random_streams(dim, threshold, max_states):
    rng = np.random.default_rng(dim)
    fresh = rng.normal(size=(1500, dim)) * rng.uniform(0.1, 3.0)
    # Repeats and near-repeats of earlier states, plus large offsets (the filter's rounding case).
    picks = fresh[rng.integers(0, 1500, size=1500)] + rng.normal(scale=threshold / 3, size=(1500, dim)) * (rng.random((1500, 1)) < 0.5)
    stream = np.concatenate([fresh, picks, fresh[:200]])[rng.permutation(3200)] + 100.0
    m = EECL(dim, threshold=threshold, max_exploration_reward=0.75, reward_decay=0.997, max_states=max_states)
    got = [m.bonus(s) for s in stream]
    want, n, memory = brute_force_bonuses(stream, threshold, 0.75, 0.997, max_states)
    assert got == want  # identical, not approximately equal
    assert m.n_novel == n and len(m) == len(memory) <= max_states
    np.testing.assert_array_equal(m.states, np.array(memory))


def test_states_exactly_at_threshold_in_many_dimensions_agree_with_brute_force():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(50, 8))
    direction = rng.normal(size=(50, 8))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    stream = np.concatenate([base, base + 0.25 * direction, base + np.nextafter(0.25, 0) * direction])
    m = EECL(8, threshold=0.25, max_states=1000)
    got = [m.bonus(s) for s in stream]
    want, _, _ = brute_force_bonuses(stream, 0.25, 0.75, 0.997, 1000)
    assert got == want


def test_one_huge_state_in_memory_keeps_the_boundary_exact():
    """The filter's rounding slack grows with the largest state ever stored; a loose filter must
    only cost time, never change an answer (a state at exactly the threshold stays novel)."""
    rng = np.random.default_rng(1)
    base = rng.normal(size=(200, 6))
    direction = rng.normal(size=(200, 6))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    stream = np.concatenate([[np.full(6, 1e7)], base, base + 0.5 * direction, base + np.nextafter(0.5, 0) * direction])
    m = EECL(6, threshold=0.5, max_states=300)
    got = [m.bonus(s) for s in stream]
    want, _, memory = brute_force_bonuses(stream, 0.5, 0.75, 0.997, 300)
    assert got == want
    np.testing.assert_array_equal(m.states, np.array(memory))


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_states_too_large_for_the_expansion_still_follow_the_rule():
    """Norms beyond ~1e154 overflow ||x||^2; the filter must then fall back to exact distances."""
    huge = np.full(4, 1e200)
    stream = [huge, huge, huge + 1e190, np.zeros(4), np.zeros(4)]
    m = EECL(4, threshold=0.5)
    want, _, _ = brute_force_bonuses(stream, 0.5, 0.75, 0.997, 1000)
    assert [m.bonus(s) for s in stream] == want
    assert want[1] == 0.0  # a repeat of a huge state is not novel


def test_is_novel_does_not_change_the_memory():
    m = EECL(2, threshold=0.5)
    assert m.is_novel(np.zeros(2))
    assert len(m) == 0 and m.n_novel == 0


def test_state_dict_round_trip_continues_the_same_sequence():
    rng = np.random.default_rng(1)
    stream = rng.normal(size=(400, 4))
    a = EECL(4, threshold=1.0, max_states=30)
    for s in stream[:200]:
        a.bonus(s)
    b = EECL(4, threshold=1.0, max_states=30)
    b.load_state_dict(a.state_dict())
    assert [a.bonus(s) for s in stream[200:]] == [b.bonus(s) for s in stream[200:]]


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"threshold": -0.1}, "threshold"),
        ({"max_states": 0}, "max_states"),
        ({"reward_decay": 0.0}, "reward_decay"),
        ({"reward_decay": 1.5}, "reward_decay"),
        ({"max_exploration_reward": -1.0}, "max_exploration_reward"),
        ({"threshold": float("nan")}, "threshold"),
    ],
)
def test_bad_parameters_are_rejected_naming_the_parameter(kwargs, field):
    with pytest.raises(ValueError, match=field):
        EECL(4, **kwargs)


def test_wrong_state_shape_or_nan_is_rejected():
    m = EECL(3)
    with pytest.raises(ValueError, match=r"shape \(4,\).*\(3,\)"):
        m.bonus(np.zeros(4))
    with pytest.raises(ValueError, match="NaN"):
        m.bonus(np.array([0.0, np.nan, 0.0]))


def test_exact_distances_is_euclidean():
    np.testing.assert_allclose(exact_distances(np.array([[3.0, 4.0], [0.0, 0.0]]), np.zeros(2)), [5.0, 0.0])


@pytest.mark.parametrize("dim,threshold,scale", [(60, 0.1, 0.05), (60, 2.0, 1.0), (4, 0.3, 0.5)])
def test_large_memory_hash_grid_matches_brute_force(dim, threshold, scale):
    """Past NoveltyIndex.grid_from states the index switches to its hash grid; still exact."""
    rng = np.random.default_rng(7)
    walk = np.cumsum(rng.normal(scale=scale, size=(5000, dim)), axis=0)
    stream = np.concatenate([walk, walk[rng.integers(0, 5000, 1000)] + rng.normal(scale=threshold / 2, size=(1000, dim))])
    m = EECL(dim, threshold=threshold, max_states=4500)
    got = [m.bonus(s) for s in stream]
    assert m._index._axes is not None  # the grid was in use
    want, n, memory = brute_force_bonuses(stream, threshold, 0.75, 0.997, 4500)
    assert got == want and m.n_novel == n
    np.testing.assert_array_equal(m.states, np.array(memory))


def test_memory_exactly_grid_from_states_large_uses_the_grid_and_stays_exact():
    from eecl_lite.eecl import NoveltyIndex

    rng = np.random.default_rng(11)
    n = NoveltyIndex.grid_from
    stream = np.cumsum(rng.normal(scale=0.05, size=(n + 600, 60)), axis=0)
    m = EECL(60, threshold=0.1, max_states=n)
    got = [m.bonus(s) for s in stream]
    assert m._index._axes is not None  # built when the memory filled, then evicting
    want, _, memory = brute_force_bonuses(stream, 0.1, 0.75, 0.997, n)
    assert got == want
    np.testing.assert_array_equal(m.states, np.array(memory))


def test_grid_state_survives_a_state_dict_round_trip_and_low_dimensions():
    rng = np.random.default_rng(3)
    stream = np.cumsum(rng.normal(scale=1.0, size=(6000, 2)), axis=0)  # 2-D: fewer than 3 hashed axes
    a = EECL(2, threshold=0.05, max_states=5000)
    for s in stream[:5000]:
        a.bonus(s)
    assert a._index._axes is not None
    b = EECL(2, threshold=0.05, max_states=5000)
    b.load_state_dict(a.state_dict())
    assert [a.bonus(s) for s in stream[5000:]] == [b.bonus(s) for s in stream[5000:]]


def test_every_method_builds_its_modules_through_the_registry():
    from eecl_lite import method
    from eecl_lite.bonus import bonus_modules
    from eecl_lite.config import RunConfig

    assert set(method.names()) >= {"td3", "eecl", "eecl-authors-code", "decay-only", "rnd"}
    built = {name: bonus_modules(RunConfig(method=name), 3) for name in method.names()}
    kinds = {name: [type(m).__name__ for m in modules] for name, modules in built.items()}
    assert kinds == {"td3": [], "eecl": ["EECL"], "eecl-authors-code": ["EECL", "EECL"], "decay-only": ["DecayOnly"], "rnd": ["RND"]}
    # the authors' code: two modules, 0.75/0.997 and 0.5/0.999, on the same threshold and capacity
    assert [(m.max_exploration_reward, m.reward_decay) for m in built["eecl-authors-code"]] == [(0.75, 0.997), (0.5, 0.999)]
    assert (built["eecl"][0].max_exploration_reward, built["eecl"][0].reward_decay, built["eecl"][0].state_dim) == (0.75, 0.997, 3)


@pytest.mark.parametrize("method", ["td3", "eecl", "eecl-authors-code", "decay-only"])
def test_a_runs_bonus_ceiling_is_what_its_modules_pay_when_every_state_is_novel(method):
    """The pages draw ``bonus_ceiling`` as each variant's limit: the modules the run really builds,
    shown ever-new states, must approach it from below and never pass it."""
    from eecl_lite.bonus import bonus_ceiling, bonus_modules, bonus_schedules
    from eecl_lite.config import RunConfig

    config = RunConfig(method=method).replace(threshold=0.5, standardize=False)
    modules = bonus_modules(config, 1)
    paid = sum(m.bonus(np.array([float(t)])) for t in range(20_000) for m in modules)  # every state 1 apart: all novel
    ceiling = bonus_ceiling(config)
    assert len(bonus_schedules(config)) == len(modules)
    assert paid <= ceiling and ceiling - paid < 1e-6 * max(ceiling, 1.0)
    assert bonus_ceiling(config.replace(standardize=True)) == ceiling  # the transform changes who is paid, not how much


def test_the_novelty_test_leaves_the_users_blas_threads_as_it_found_them():
    """From a plain script the filter's product runs on the calling thread (the CLI's speed) and
    the user's BLAS thread count is put back after each one; the bonuses are the rule's either way."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]

    stream = np.random.default_rng(3).uniform(-1, 1, size=(1500, 60))
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        mine = EECL(60, threshold=5.0)  # about half the states novel: both answers exercised
        got = [mine.bonus(s) for s in stream]
        assert blas_threads() == before
    with threadpool_limits(limits=1, user_api="blas"):
        single = EECL(60, threshold=5.0)
        assert [single.bonus(s) for s in stream] == got
