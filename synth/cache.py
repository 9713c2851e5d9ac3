"""Bounded caches of results by content, for the searches that ask the same question again.

The keys are content digests (:meth:`synth.certify.loop.SampledDataSystem.signature` and the
options), never object identities: equal inputs give the cached result, and an input changed in
place gets a new key.  Only results that do not depend on the calls before them are cached (the
solves are fresh, :func:`synth.certify.split._solve_fresh`), so a cached result is the one a new
computation would give.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

from .exceptions import InputError

__all__ = ["LRUCache"]

V = TypeVar("V")


class LRUCache(Generic[V]):
    """At most ``size`` values by key; the least recently used is dropped beyond it.

    Examples
    --------
    >>> cache = LRUCache[int](2)
    >>> cache.get("a", lambda: 1), cache.get("b", lambda: 2), cache.get("a", lambda: 99)
    (1, 2, 1)
    >>> cache.get("c", lambda: 3), "b" in cache, "a" in cache
    (3, False, True)
    """

    def __init__(self, size: int) -> None:
        if size < 1:
            raise InputError(f"an LRUCache holds at least one value, got size {size!r}")
        self.size = size
        self._values: OrderedDict[Hashable, V] = OrderedDict()

    def get(self, key: Hashable, compute: Callable[[], V]) -> V:
        """The value of ``key``, computed by ``compute()`` (and kept) when it is not held."""
        if key in self._values:
            self._values.move_to_end(key)
            return self._values[key]
        value = compute()
        self._values[key] = value
        while len(self._values) > self.size:
            self._values.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every value."""
        self._values.clear()

    def __contains__(self, key: Hashable) -> bool:
        return key in self._values

    def __len__(self) -> int:
        return len(self._values)
