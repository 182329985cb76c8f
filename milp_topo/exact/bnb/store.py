"""The memory allowance of the search and the bounded store of its open stay-set roots.

The depth-first placement search needs memory polynomial in ``n`` (its
recursion is at most ``n^2`` decisions deep and each bound works on a few
``n x n x n`` arrays).  What grows without bound is the number of stay sets
(``2^(n-1)`` for a ``Gi`` star with unlimited budgets), whose roots are kept,
with their bounds, to be searched best-first.  :class:`RootStore` keeps at most
as many as the allowance holds; when it is full it drops the roots with the
largest bounds and remembers the least bound it dropped, which stays a valid
bound on every tree below a dropped root (``models/bnb.md`` section 4).
"""

from __future__ import annotations

import heapq
import os

import numpy as np

from .flows import MEMO_BYTES

__all__ = ["RootStore", "default_memory_limit", "working_bytes", "entry_bytes"]

_FALLBACK_MEMORY = 2 << 30  # when the machine's memory cannot be read
_MEMORY_SHARE = 4  # the default allowance is a quarter of physical memory


def default_memory_limit() -> int:
    """A quarter of the machine's physical memory in bytes (2 GiB if it cannot be read).

    Examples
    --------
    >>> default_memory_limit() >= 1
    True
    """
    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        size = os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return _FALLBACK_MEMORY
    if pages <= 0 or size <= 0:
        return _FALLBACK_MEMORY
    return max(1, pages * size // _MEMORY_SHARE)


def working_bytes(n: int) -> int:
    """An upper estimate of the search's memory besides the stored roots, in bytes.

    The instance facts and one placement state (about a dozen ``n x n``
    arrays), the temporaries of a bound (a few ``n^3`` float arrays), and the
    depth-first recursion (``n^2`` frames holding ``O(n)`` each), and the four
    bounded memos of least cuts (``flows.MEMO_BYTES`` each).
    """
    return 32 * n**3 + 2 * n * n * (n + 400) + 128 * n * n + 4 * MEMO_BYTES


def entry_bytes(n: int) -> int:
    """Bytes of one stored root: its bound, its index and its stay set packed to bits, with Python's overheads."""
    return 256 + (n + 7) // 8


class RootStore:
    """At most ``capacity`` stay-set roots ``(bound, index, stay set)``; the largest bounds are dropped.

    ``dropped`` is the least bound of a root not kept (``inf`` while none is):
    every tree below a dropped root costs at least that much.

    Examples
    --------
    >>> store = RootStore(3, capacity=2)
    >>> for lb, k in ((5.0, 0), (1.0, 1), (3.0, 2)):
    ...     store.push(lb, k, np.array([True, k > 0, False]))
    >>> [(lb, k) for lb, k, _ in store.ordered()], store.dropped
    ([(1.0, 1), (3.0, 2)], 5.0)
    """

    def __init__(self, n: int, capacity: int):
        self.n = n
        self.capacity = max(0, int(capacity))
        self._heap: list[tuple[float, int, bytes]] = []  # (-bound, -index, packed): the largest bound on top
        self.dropped = np.inf
        self.peak = 0
        self.dropped_count = 0

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, bound: float, index: int, stay: np.ndarray) -> None:
        """Keep a root, unless the store is full of roots with smaller bounds."""
        if bound >= self.dropped or self.capacity == 0:
            self.dropped = min(self.dropped, bound)
            self.dropped_count += 1
            return
        heapq.heappush(self._heap, (-bound, -index, np.packbits(stay).tobytes()))
        if len(self._heap) > self.capacity:
            worst, _, _ = heapq.heappop(self._heap)
            self.dropped = min(self.dropped, -worst)
            self.dropped_count += 1
        self.peak = max(self.peak, len(self._heap))

    def ordered(self) -> list[tuple[float, int, bytes]]:
        """The kept roots in increasing ``(bound, index)``; the store is emptied."""
        heap, self._heap = self._heap, []
        for i, (b, k, packed) in enumerate(heap):  # in place: one tuple at a time
            heap[i] = (-b, -k, packed)
        heap.sort()  # indices are unique, so the packed sets are never compared
        return heap

    def unpack(self, packed: bytes) -> np.ndarray:
        """The stay set of a stored root as a boolean mask."""
        return np.unpackbits(np.frombuffer(packed, dtype=np.uint8), count=self.n).astype(bool)
