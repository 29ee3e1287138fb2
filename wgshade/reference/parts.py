"""The reference's work side by side on the host's cores.

NumPy releases the GIL inside its array loops, so threads run its arithmetic in parallel.
Every per-pixel value of the reference depends on that pixel alone, and every chunk of
(triangle, pixel) pairs on that chunk alone, so splitting the work changes no bit of the
result: the parts are put back together in order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..limits import THREADS

MIN_PART = 16384  # pixels: a smaller part costs more to start than it saves


def by_parts(fn: Callable[[slice], np.ndarray], n: int, *, threads: int | None = None) -> np.ndarray:
    """``fn`` over consecutive slices of range(n), in threads, concatenated in order.

    ``fn(part)`` returns the rows of ``part`` (its length along axis 0): the same as
    ``fn(slice(0, n))`` when each row depends on its own inputs alone.
    """
    parts = min(threads or THREADS, max(1, n // MIN_PART))
    if parts == 1:
        return fn(slice(0, n))
    bounds = np.linspace(0, n, parts + 1).astype(int)
    with ThreadPoolExecutor(parts) as pool:
        return np.concatenate(list(pool.map(fn, [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)])))


def ahead(fn: Callable, items: Iterable, *, threads: int | None = None) -> Iterator:
    """``fn(item)`` of each item, in order, the next ones computed in threads while the
    caller uses one: at most ``threads`` results wait at any time (bounded memory)."""
    depth = threads or THREADS
    if depth == 1:
        yield from map(fn, items)
        return
    with ThreadPoolExecutor(depth) as pool:
        pending: deque = deque()
        for item in items:
            pending.append(pool.submit(fn, item))
            if len(pending) > depth:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
