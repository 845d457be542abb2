"""The one memo of computed values: least recently used, bounded in entries or in bytes, safe across threads.

One command asks for the same computation many times (the same discrete step in every output step of a
grid, a voyage's segment plants in every budget, a sweep's plant point for every magnitude). Each such
cache of the package is a :class:`Memo`:

===================================================  ==========================  ======================
what                                                 where                       bound
===================================================  ==========================  ======================
discrete steps (Φ, Q_d and its factor)               ``stochastic.propagation``  64 MiB
the design filter's steps (Φ, Q_d)                   ``filtering.design``        32 MiB
a voyage's output rows                               ``engine.voyage``           64 MiB
built plants (single-axis, three-axis)               ``plant.singleaxis``,       64, 4096 plants
                                                     ``plant.threeaxis``
a sweep's unit-magnitude plant responses             ``design.sweep_evaluation`` 64 responses
===================================================  ==========================  ======================

A key is everything the computation reads (its caller says what); a hit is the stored value itself, so a
caller stores only what it will not change (arrays made read-only). Beyond a bound the least recently used
entries go; a value larger than the byte bound on its own is not stored. A bound of 0 keeps nothing (every
value computed again), which is how a benchmark turns a memo off.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any, Hashable


class Memo:
    """A least-recently-used memo.

    Parameters
    ----------
    max_items : int, optional
        Most entries held; None for no bound on their number.
    max_bytes : int, optional
        Most bytes held, the sum of the sizes :meth:`put` was told; None for no bound on the bytes.

    Attributes
    ----------
    nbytes : int
        Bytes held now (the sizes of the entries held, as :meth:`put` was told them).
    """

    def __init__(self, *, max_items: int | None = None, max_bytes: int | None = None):
        self.max_items = max_items
        self.max_bytes = max_bytes
        self.nbytes = 0
        self._items: "OrderedDict[Hashable, tuple[Any, int]]" = OrderedDict()
        self._lock = threading.Lock()     # (a Dask worker may run several pieces in threads)

    def __len__(self) -> int:
        return len(self._items)

    def keys(self) -> list:
        """The keys held, least recently used first."""
        with self._lock:
            return list(self._items)

    def get(self, key: Hashable) -> Any:
        """The value stored under ``key`` (then the most recently used), or None."""
        with self._lock:
            hit = self._items.get(key)
            if hit is None:
                return None
            self._items.move_to_end(key)
            return hit[0]

    def put(self, key: Hashable, value: Any, nbytes: int = 0) -> Any:
        """Store ``value`` under ``key`` (its size ``nbytes``, counted against ``max_bytes``), then drop the
        least recently used entries beyond the bounds; a value larger than ``max_bytes`` alone is not stored.

        Returns
        -------
        object
            ``value``, stored or not.
        """
        nbytes = int(nbytes)
        with self._lock:
            if self.max_bytes is not None and nbytes > self.max_bytes:
                return value
            old = self._items.pop(key, None)
            if old is not None:
                self.nbytes -= old[1]
            self._items[key] = (value, nbytes)
            self.nbytes += nbytes
            while self._items and self._over():
                _, (_, dropped) = self._items.popitem(last=False)
                self.nbytes -= dropped
        return value

    def _over(self) -> bool:
        return (self.max_items is not None and len(self._items) > self.max_items) or \
            (self.max_bytes is not None and self.nbytes > self.max_bytes)

    def clear(self) -> None:
        """Forget every entry."""
        with self._lock:
            self._items.clear()
            self.nbytes = 0
