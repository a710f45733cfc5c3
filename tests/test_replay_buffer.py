"""The replay buffer: FIFO ring, uniform sampling within what is stored, terminal flags."""

import numpy as np
import pytest

from eecl_lite import ReplayBuffer


def fill(buffer, n, start=0):
    for k in range(start, start + n):
        buffer.add(np.full(2, k), np.full(1, -k), float(k), np.full(2, k + 1), terminated=(k % 5 == 4))


def test_ring_overwrites_the_oldest_transition():
    b = ReplayBuffer(2, 1, capacity=4)
    fill(b, 6)
    assert len(b) == 4 and b.ptr == 2
    assert sorted(b.reward[:, 0].tolist()) == [2.0, 3.0, 4.0, 5.0]


def test_sample_draws_only_stored_transitions_and_keeps_them_aligned():
    b = ReplayBuffer(2, 1, capacity=100)
    fill(b, 10)
    batch = b.sample(256, np.random.default_rng(0))
    r = batch.reward[:, 0].numpy()
    assert set(r.tolist()) <= set(range(10)) and len(set(r.tolist())) == 10
    np.testing.assert_array_equal(batch.state[:, 0].numpy(), r)
    np.testing.assert_array_equal(batch.next_state[:, 0].numpy(), r + 1)
    np.testing.assert_array_equal(batch.action[:, 0].numpy(), -r)
    np.testing.assert_array_equal(batch.not_done[:, 0].numpy(), (r % 5 != 4).astype(np.float32))


def test_sample_from_empty_buffer_is_an_error():
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(2, 1, 10).sample(4, np.random.default_rng(0))


def test_state_dict_round_trip():
    a = ReplayBuffer(2, 1, capacity=8)
    fill(a, 11)
    b = ReplayBuffer(2, 1, capacity=8)
    b.load_state_dict(a.state_dict())
    assert (b.ptr, b.size) == (a.ptr, a.size)
    for name in ("state", "action", "reward", "next_state", "not_done"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
