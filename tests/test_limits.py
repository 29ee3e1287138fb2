"""Host resources (wgshade/limits.py): the threads that NumPy work is split across, and the
caches bounded in bytes as well as entries."""

from __future__ import annotations

import os
import time

import pytest

from wgshade import limits


def test_threaded_map_keeps_the_order_and_raises_an_items_error(monkeypatch):
    monkeypatch.setattr(limits, "THREADS", 3)
    assert limits.threaded_map(lambda x: x * x, range(20)) == [x * x for x in range(20)]
    assert limits.threaded_map(lambda x: -x, [5]) == [-5]

    def fails_at_7(x):
        if x == 7:
            raise ValueError("item 7")
        return x

    with pytest.raises(ValueError, match="item 7"):
        limits.threaded_map(fails_at_7, range(10))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
# Python 3.12+ warns of a fork with threads running: forking with the pool's threads is the point
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded, use of fork:DeprecationWarning")
def test_a_forked_child_gets_threads_of_its_own(monkeypatch):
    """A child forked after the pool was made inherits it without its threads: a map on it
    would wait forever, so the child makes its own pool."""
    monkeypatch.setattr(limits, "THREADS", 2)
    assert limits.threaded_map(lambda x: x + 1, [1, 2]) == [2, 3]  # the pool exists now
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: report and leave at once, whatever happens
        try:
            os.write(write, bytes(limits.threaded_map(lambda x: x + 1, [1, 2, 3])))
        finally:
            os._exit(0)
    os.close(write)
    deadline = time.monotonic() + 20
    while os.waitpid(pid, os.WNOHANG) == (0, 0):
        if time.monotonic() > deadline:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            pytest.fail("the forked child's threaded_map did not finish")
        time.sleep(0.01)
    assert os.read(read, 16) == bytes([2, 3, 4])
    os.close(read)


def test_a_bounded_cache_drops_the_least_recently_used_past_either_bound():
    cache = limits.BoundedCache(3, 25, size=len)
    for key in "abc":
        cache.put(key, "x" * 10)
    assert cache.get("a") == "x" * 10  # now the most recent: "b" goes first
    cache.put("d", "x" * 10)
    assert "b" not in cache and len(cache) == 3 and all(k in cache for k in "acd")
    cache.put("e", "x" * 85)  # "c" goes for the count; the newest is not counted in the bytes
    assert [k for k in "acde" if k in cache] == ["a", "d", "e"]
    cache.put("f", "x" * 5)  # "a" for the count, then "d" and "e" for the bytes (10 + 85 > 25)
    assert [k for k in "adef" if k in cache] == ["f"]
    cache.put("g", "x" * 500)  # kept whatever its size: its caller is using it
    assert cache.get("f") == "x" * 5 and cache.get("g") == "x" * 500
    cache.put("g", "y")  # a new value for a key replaces it
    assert cache.get("g") == "y" and len(cache) == 2
    assert [v for v in cache.values()] == ["x" * 5, "y"]  # the least recently used first
    cache.clear()
    assert len(cache) == 0 and cache.get("g") is None


def test_a_bounded_cache_counts_entries_as_they_are_now_and_keeps_what_it_is_told_to():
    sizes = {"a": 1, "b": 1, "c": 1}
    grown = limits.BoundedCache(10, 15, size=sizes.get)
    grown.put("a", "a")
    grown.put("b", "b")
    sizes["a"] = 100  # grown since it was put: counted at its size now
    grown.put("c", "c")
    assert grown.values() == ["b", "c"]
    pinned = limits.BoundedCache(2, 100, size=len, keep=lambda v: v.startswith("k"))
    for key in ("k1", "x", "y"):
        pinned.put(key, key)
    assert pinned.values() == ["k1", "x", "y"]  # past the count, but the oldest is kept, and what came after it
    pinned.get("k1")
    pinned.put("z", "z")
    assert pinned.values() == ["k1", "z"]  # "x" and "y" go; "k1" is held where it now stands
