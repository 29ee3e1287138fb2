"""Host resources: the memory the system can give, with a clear error before asking for more,
and the cores this process may run on, with threads for NumPy work split across them."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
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
