"""Exploration-Enhanced Contrastive Learning (EECL): the novelty bonus of Section III.

Paper symbols and their names here:

=====================  ==========================  =========================================
paper                  code                        meaning
=====================  ==========================  =========================================
S (state buffer)       ``EECL.states``             FIFO memory of novel states, Eq. (3)
epsilon                ``threshold``               novelty radius, Eq. (5)
r_max                  ``max_exploration_reward``  bonus of the first novel state, Eq. (6)
gamma (Eq. 6)          ``reward_decay``            decay per novel state, Eq. (6)
n                      ``n_novel``                 novel states found so far, Eq. (6)
|S| max                ``max_states``              capacity of the memory
=====================  ==========================  =========================================

The rule (it is the contract other code and the tests rely on): a state ``s`` is novel when the
memory is empty or ``min_i ||s - S_i||_2 >= threshold``. A novel state is stored (the oldest state
is dropped first when the memory is full) and the k-th novel state (k = 0, 1, ...) earns
``max_exploration_reward * reward_decay**k``; a state that is not novel earns exactly 0.

The paper keeps a KD-tree and rebuilds it after every insertion (Eq. 4). The test only asks
*whether any stored state lies closer than the threshold*, so an exact scan with a cheap filter
(and, for memories of many thousands of states, a hash grid) does the same job at a fraction of
the cost; see ``NoveltyIndex``.
"""

from __future__ import annotations

import itertools
from collections import deque
from typing import Any

import numpy as np

from eecl_lite.config import EECLConfig

__all__ = ["EECL", "NoveltyIndex", "exact_distances"]


def exact_distances(stored: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Euclidean distances from ``state`` to every row of ``stored``, in float64.

    This is the definition of distance the rule uses (``numpy.linalg.norm`` along rows); every
    index must agree with it to the last bit, so it is the only place distances are computed.
    """
    diff = np.asarray(stored, dtype=np.float64) - np.asarray(state, dtype=np.float64)
    return np.linalg.norm(diff, axis=1)


class _OneThreadProduct:
    """``np.dot(a, b, out=out)`` on the calling thread alone, whatever the user's BLAS threads.

    OpenBLAS spreads a matrix-vector product of the filter's size over its threads, and handing
    60,000 multiply-adds to another core costs more than it saves: on a busy machine, several
    times the product itself. A library cannot limit its user's threads for a whole process, as
    the CLI does, so this sets numpy's OpenBLAS to one thread for the one product and puts back
    the count it found, through the two C functions threadpoolctl finds (about a microsecond).
    With any other BLAS, or if they cannot be found, it is the plain product. The count is the
    process's: a thread of the user's that changes it (or runs OpenBLAS) during those microseconds
    races with this one, so a program that calls EECL from several threads should limit BLAS to
    one thread itself, as the CLI does (the product then runs plainly).
    """

    def __init__(self) -> None:
        self._get: Any = None
        self._set: Any = None

    def __call__(self, a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
        if self._get is None:
            self._find()
        n = self._get() if self._get else 1
        if n <= 1:
            np.dot(a, b, out=out)
            return
        try:
            self._set(1)
            np.dot(a, b, out=out)
        finally:
            self._set(n)

    def _find(self) -> None:
        self._get = False  # looked for once; False: not found
        try:
            from threadpoolctl import ThreadpoolController

            libs = [c for c in ThreadpoolController().select(internal_api="openblas").lib_controllers if "numpy" in str(c.filepath)]
            if len(libs) == 1:
                get, put = libs[0]._get_symbol("openblas_get_num_threads"), libs[0]._get_symbol("openblas_set_num_threads")
                if get is not None and put is not None:
                    self._get, self._set = get, put
        except Exception:  # threadpoolctl's internals moved: fall back to the plain product
            self._get = False


_one_thread_dot = _OneThreadProduct()


class NoveltyIndex:
    """A FIFO ring of states that answers "is any stored state closer than r?" exactly.

    Two exact filters find the few stored states that could lie within ``r``; only those are
    checked with ``exact_distances``, so the answer is the rule's on every input:

    * up to ``grid_from`` states, one matrix-vector product gives every squared distance as
      ``||x||^2 + ||q||^2 - 2 x.q``, with a slack for its rounding error (the slack grows with the
      largest state ever stored, a bound that is loose only for memories of wildly mixed scales);
    * beyond that (memories of many thousands of states), a hash grid over the three coordinates
      that vary most: a state within ``r`` of ``q`` differs from it by less than ``r`` in every
      coordinate, so it sits in one of the 27 cells around ``q``'s cell (cells are ``r`` wide; the
      margin for rounding assumes coordinates below about 1e6 times ``r`` in magnitude). The cost per query then
      depends on how crowded those cells are, not on the size of the memory.
    """

    grid_from = 3000  # below this the full scan is cheaper (benchmarks/eecl_grid_crossover.py)

    def __init__(self, state_dim: int, capacity: int, radius: float | None = None) -> None:
        self.state_dim = state_dim
        self.capacity = capacity
        self.radius = radius  # the grid serves this radius; other radii use the full scan
        self._x = np.zeros((capacity, state_dim), dtype=np.float64)
        self._half_sq = np.zeros(capacity, dtype=np.float64)  # ||x||^2 / 2 of each slot
        self._sq_max = 0.0  # the largest ||x||^2 ever stored: bounds the rounding error for all
        self._buf = np.empty(capacity, dtype=np.float64)  # the filter's scratch, reused per query
        self._size = 0
        self._next = 0  # slot the next insertion overwrites (the oldest once full)
        # Relative rounding error of the expansion: a few ulps per term of the dot products.
        self._slack = max(1e-12, 8 * state_dim * np.finfo(np.float64).eps)
        self._axes: np.ndarray | None = None  # hashed coordinates, once the grid is built
        self._cells: dict[tuple[int, ...], deque[int]] = {}
        self._slot_cell: list[tuple[int, ...] | None] = []

    def __len__(self) -> int:
        return self._size

    def add(self, state: np.ndarray) -> None:
        """Store ``state``, dropping the oldest stored state first when full."""
        slot = self._next
        if self._axes is not None:
            if self._size == self.capacity:  # the slot's state is the oldest, so first in its cell
                old = self._slot_cell[slot]
                self._cells[old].popleft()
                if not self._cells[old]:
                    del self._cells[old]
            key = self._cell(state)
            self._cells.setdefault(key, deque()).append(slot)
            self._slot_cell[slot] = key
        self._x[slot] = state
        sq = float(self._x[slot] @ self._x[slot])  # of the stored float64 copy, whatever came in
        self._half_sq[slot] = 0.5 * sq
        self._sq_max = max(self._sq_max, sq)
        self._next = (slot + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)
        if self._axes is None and self._size == self.grid_from and self.radius:
            self._build_grid()

    def any_within(self, state: np.ndarray, radius: float) -> bool:
        """True when some stored state has exact distance ``< radius`` to ``state``."""
        if self._size == 0 or radius <= 0:
            return False
        state = np.asarray(state, dtype=np.float64)
        if self._axes is not None and radius == self.radius:
            candidates = self._grid_candidates(state)
        else:
            # ||x - q||^2 = 2 (||x||^2 / 2 - x.q) + ||q||^2, so x is a candidate when
            # ||x||^2 / 2 - x.q < (r^2 - ||q||^2) / 2 plus the expansion's rounding error, which is
            # a few ulps of ||x||^2 + ||q||^2; one bound for all rows keeps the scan to a product,
            # a subtraction and a minimum.
            n = self._size
            q_sq = float(state @ state)
            bound = 0.5 * (radius * radius - q_sq + self._slack * (self._sq_max + q_sq)) + 1e-300
            if not np.isfinite(bound):  # norms beyond ~1e154 overflow the expansion: check every row
                candidates = np.arange(n)
            else:
                gap = self._buf[:n]
                _one_thread_dot(self._x[:n], state, gap)
                np.subtract(self._half_sq[:n], gap, out=gap)
                if gap.min() >= bound:  # the usual answer for a novel state: nothing within reach
                    return False
                candidates = np.flatnonzero(gap < bound)
        if candidates.size == 0:
            return False
        return bool(np.any(exact_distances(self._x[candidates], state) < radius))

    # -- the hash grid ------------------------------------------------------------------
    def _build_grid(self) -> None:
        self._axes = np.argsort(self._x[: self._size].std(axis=0))[-min(3, self.state_dim) :]
        self._offsets = list(itertools.product((-1, 0, 1), repeat=len(self._axes)))
        # Cells slightly wider than r: a state whose rounded distance is < r cannot differ by
        # r or more in a coordinate, even allowing for the rounding of that distance.
        self._cell_size = self.radius * (1 + 1e-9)
        self._slot_cell = [None] * self.capacity
        for slot in (np.arange(self._size) + (self._next if self._size == self.capacity else 0)) % self.capacity:
            key = self._cell(self._x[slot])
            self._cells.setdefault(key, deque()).append(int(slot))
            self._slot_cell[slot] = key

    def _cell(self, state: np.ndarray) -> tuple[int, ...]:
        return tuple(np.floor(state[self._axes] / self._cell_size).astype(np.int64).tolist())

    def _grid_candidates(self, state: np.ndarray) -> np.ndarray:
        home = self._cell(state)
        cells = self._cells
        found = [cells[c] for c in (tuple(h + o for h, o in zip(home, off)) for off in self._offsets) if c in cells]
        if not found:
            return np.empty(0, dtype=np.int64)
        return np.fromiter((slot for cell in found for slot in cell), dtype=np.int64)

    def ordered(self) -> np.ndarray:
        """The stored states, oldest first (a copy)."""
        if self._size < self.capacity:
            return self._x[: self._size].copy()
        return np.concatenate([self._x[self._next :], self._x[: self._next]])

    def load(self, states: np.ndarray) -> None:
        """Replace the contents by ``states`` (oldest first), as ``ordered`` returned them."""
        self._size, self._next, self._axes, self._sq_max = 0, 0, None, 0.0
        self._cells, self._slot_cell = {}, []
        for s in states:
            self.add(s)


class EECL:
    """The EECL novelty memory and its decaying exploration bonus (paper Section III).

    :param state_dim: length of the state vectors.
    :param threshold: novelty radius epsilon (>= 0); a state at distance exactly epsilon from
        its nearest stored state is novel (Eq. 5 uses ``>=``).
    :param max_exploration_reward: r_max, the bonus of the first novel state (>= 0).
    :param reward_decay: gamma in Eq. (6), in (0, 1].
    :param max_states: capacity of the FIFO memory (>= 1).
    """

    def __init__(
        self,
        state_dim: int,
        threshold: float = EECLConfig.threshold,
        max_exploration_reward: float = EECLConfig.max_exploration_reward,
        reward_decay: float = EECLConfig.reward_decay,
        max_states: int = EECLConfig.max_states,
    ) -> None:
        _check("state_dim", state_dim, int(state_dim) == state_dim and state_dim >= 1, "an integer >= 1")
        # The defaults and the rules are EECLConfig's (it raises ConfigError, a ValueError, naming the field).
        knobs = EECLConfig(threshold=threshold, max_exploration_reward=max_exploration_reward, reward_decay=reward_decay,
                           max_states=int(max_states) if int(max_states) == max_states else max_states)  # fmt: skip
        self.state_dim = int(state_dim)
        self.threshold = knobs.threshold
        self.max_exploration_reward = knobs.max_exploration_reward
        self.reward_decay = knobs.reward_decay
        self.max_states = knobs.max_states
        self.n_novel = 0
        self._index = NoveltyIndex(self.state_dim, self.max_states, radius=self.threshold)

    def __len__(self) -> int:
        return len(self._index)

    def __repr__(self) -> str:
        return (
            f"EECL(state_dim={self.state_dim}, threshold={self.threshold}, "
            f"max_exploration_reward={self.max_exploration_reward}, reward_decay={self.reward_decay}, "
            f"max_states={self.max_states}; stored={len(self)}, n_novel={self.n_novel})"
        )

    @property
    def states(self) -> np.ndarray:
        """The stored states, oldest first, shape ``(len(self), state_dim)``."""
        return self._index.ordered()

    @property
    def current_bonus(self) -> float:
        """What the next novel state would earn: ``r_max * decay**n_novel`` (Eq. 6)."""
        return self.max_exploration_reward * self.reward_decay**self.n_novel

    def is_novel(self, state: np.ndarray) -> bool:
        """Eq. (5): no stored state lies closer than the threshold. Changes nothing."""
        return not self._index.any_within(self._as_state(state), self.threshold)

    def bonus(self, state: np.ndarray) -> float:
        """The exploration reward r_e of ``state``; a novel state is stored (Eqs. 3, 5, 6)."""
        s = self._as_state(state)
        if self._index.any_within(s, self.threshold):
            return 0.0
        r_e = self.current_bonus
        self._index.add(s)
        self.n_novel += 1
        return r_e

    def update(self, states: np.ndarray) -> None:
        """EECL learns nothing: its memory changes only as it scores (``bonus``)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where this memory stands."""
        return {"n_novel": self.n_novel, "states": self.states}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        states = np.asarray(state["states"], dtype=np.float64)
        n_novel = state["n_novel"]
        if states.ndim != 2 or states.shape[1] != self.state_dim or len(states) > self.max_states:
            raise ValueError(f"EECL state of shape {states.shape} does not fit state_dim={self.state_dim}, max_states={self.max_states}")
        if not np.all(np.isfinite(states)):
            raise ValueError("EECL state holds NaN or infinite states")
        # Every stored state was novel once, so n_novel can never be below the memory's size.
        if isinstance(n_novel, bool) or not isinstance(n_novel, (int, np.integer)) or n_novel < len(states):
            raise ValueError(f"EECL state: n_novel must be an integer >= the {len(states)} stored states, got {n_novel!r}")
        self._index.load(states)
        self.n_novel = int(n_novel)

    def _as_state(self, state: np.ndarray) -> np.ndarray:
        s = np.asarray(state, dtype=np.float64)
        if s.shape not in ((self.state_dim,), (1, self.state_dim)):
            raise ValueError(f"state of shape {s.shape}: EECL scores one state, of shape ({self.state_dim},) or (1, {self.state_dim})")
        s = s.reshape(-1)
        if not np.all(np.isfinite(s)):
            raise ValueError("state contains NaN or infinity; EECL cannot measure its novelty")
        return s


def _check(name: str, value: object, ok: bool, expected: str) -> None:
    if not ok:
        raise ValueError(f"{name} must be {expected}, got {value!r}")
