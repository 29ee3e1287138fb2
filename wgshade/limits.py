"""Host resources: the memory the system can give, with a clear error before asking for more,
caches bounded in bytes as well as entries, and the cores this process may run on, with
threads for NumPy work split across them."""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import ThreadPoolExecutor

from .errors import SceneError


def host_cores() -> int:
    """The cores this process may run on (a CI runner's share, where affinity limits it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


THREADS = max(1, min(4, host_cores()))  # beyond 4, memory bandwidth, not cores, bounds NumPy here
_pool: tuple[int, ThreadPoolExecutor] | None = None  # (the process that made it, the pool)
_pool_lock = threading.Lock()


def threaded_map(fn: Callable, items: Sequence) -> list:
    """``[fn(item) for item in items]``, in order, the items spread over :data:`THREADS`
    threads kept for the process (NumPy releases the GIL in its array loops); a failing
    item's error is raised here. Meant for work that does not itself call this."""
    if THREADS == 1 or len(items) < 2:
        return [fn(item) for item in items]
    global _pool
    with _pool_lock:
        if _pool is None or _pool[0] != os.getpid():  # a forked child has the pool but not its threads
            _pool = os.getpid(), ThreadPoolExecutor(THREADS, thread_name_prefix="wgshade-host")
        pool = _pool[1]
    return list(pool.map(fn, items))


def available_memory() -> int | None:
    """Bytes of memory the system could give this process now (Linux's MemAvailable; None
    where it is not known)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_memory(need: int, what: str, *, key: str, file: str) -> None:
    """A SceneError at ``key`` when ``need`` bytes would take more than 80 % of the memory
    available; ``what`` says what they are for ("16384 × 16384 needs ... for WHAT")."""
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise SceneError(f"{what}: about {need / 1e9:.3g} GB, more than the {have / 1e9:.3g} GB of memory available",
                         key=key, file=file)


class BoundedCache:
    """A least-recently-used cache kept to ``entries`` entries and ``nbytes`` bytes besides its
    newest entry (as ``size`` counts an entry's, when the cache is trimmed: an entry may grow
    after it is put), whichever binds first. The newest entry is kept whatever its size, since
    its caller is using it, and so is any that ``keep`` holds to: the least recently used go
    first, up to the first of those. Safe to share between threads.

    A count alone does not bound memory: eight meshes of five million triangles are about
    2 GB each way they are kept."""

    def __init__(self, entries: int, nbytes: int = 0, size: Callable[[object], int] | None = None,
                 keep: Callable[[object], bool] | None = None):
        # no ``size``: bounded by count alone (device objects whose memory the driver holds)
        self.entries, self.nbytes, self._keep = entries, nbytes, keep
        self._size = size if size is not None else (lambda _: 0)
        self._items: OrderedDict[Hashable, object] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable):
        """The entry for ``key``, now the most recently used; None where there is none."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def put(self, key: Hashable, value) -> None:
        """Keep ``value`` as the newest entry, dropping the least recently used beyond the bounds."""
        with self._lock:
            self._items.pop(key, None)
            self._items[key] = value
            older = list(self._items.values())[:-1]
            total = sum(self._size(v) for v in older)
            for old_key, old in list(self._items.items())[:-1]:
                if len(self._items) <= self.entries and total <= self.nbytes:
                    break
                if self._keep is not None and self._keep(old):
                    break
                total -= self._size(old)
                del self._items[old_key]

    def discard(self, predicate: Callable[[Hashable, object], bool]) -> None:
        """Drop every entry for whose key and value ``predicate`` is true."""
        with self._lock:
            for key in [k for k, v in self._items.items() if predicate(k, v)]:
                del self._items[key]

    def values(self) -> list:
        """The entries, the least recently used first."""
        with self._lock:
            return list(self._items.values())

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items


def array_bytes(*arrays) -> int:
    """The bytes of the NumPy arrays given (None skipped)."""
    return sum(a.nbytes for a in arrays if a is not None)
