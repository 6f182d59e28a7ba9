"""A bounded cache of built solvers (CasADi ``nlpsol`` objects and their SX pieces).

Building a spline NLP or the allocation NLP costs 10 ms - 1 s; re-solving a
built one with new parameters costs far less, so planners keep what they
built. :class:`SolverCache` is a least-recently-used map with an entry limit,
so a long-running process (a benchmark worker planning hundreds of routes)
cannot grow without bound. A planner receives a cache or uses the process's
:func:`default_cache`.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Any, Callable, Hashable

__all__ = ["SolverCache", "default_cache"]


class SolverCache:
    """LRU cache of built objects keyed by hashable shapes.

    Parameters
    ----------
    max_entries : evict the least recently used entry beyond this many (>= 1).
    """

    def __init__(self, max_entries: int = 256):
        if int(max_entries) < 1:
            raise ValueError(f"max_entries must be >= 1, got {max_entries}")
        self.max_entries = int(max_entries)
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self.hits = self.misses = self.evictions = 0

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The entry for ``key``, built by ``build()`` on a miss (and kept, evicting the oldest)."""
        try:
            value = self._data[key]
        except KeyError:
            self.misses += 1
            value = build()
            self._data[key] = value
            while len(self._data) > self.max_entries:
                self._data.popitem(last=False)
                self.evictions += 1
            return value
        self.hits += 1
        self._data.move_to_end(key)
        return value

    def __contains__(self, key: Hashable) -> bool:
        return key in self._data

    def __len__(self) -> int:
        return len(self._data)

    def clear(self) -> None:
        self._data.clear()

    def stats(self) -> dict:
        return {"entries": len(self._data), "max_entries": self.max_entries, "hits": self.hits,
                "misses": self.misses, "evictions": self.evictions}


_DEFAULT: SolverCache | None = None


def default_cache() -> SolverCache:
    """This process's cache, used by planners not handed one (created on first use)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = SolverCache()
    return _DEFAULT
