"""The ordered process map behind ``--jobs`` (``cdof.parallel``): order, who computes what,
and workers started ahead of their map."""

from __future__ import annotations

import os
import time

from cdof import parallel


def _item_and_pid(item: int) -> tuple[int, int]:
    return item, os.getpid()


def _slow_item_and_pid(item: int) -> tuple[int, int]:
    time.sleep(0.25)  # long enough for a worker to start and take some
    return item, os.getpid()


def _warm(tag: str) -> str:
    return tag


def test_results_in_order_and_the_first_item_here():
    out = list(parallel.ordered_map(_slow_item_and_pid, list(range(8)), 2))
    assert [i for i, _ in out] == list(range(8))
    assert out[0][1] == os.getpid()  # the workers are still starting: this process takes the first item
    assert any(pid != os.getpid() for _, pid in out)  # and a worker takes some


def test_a_prestarted_pool_serves_the_next_map_and_is_gone_after():
    parallel.prestart(2, _warm, "ready")
    assert 1 in parallel._PRESTARTED
    started = set(parallel._PRESTARTED[1][0]._processes)  # spawned by the warm-up tasks
    out = list(parallel.ordered_map(_slow_item_and_pid, list(range(6)), 2))
    assert [i for i, _ in out] == list(range(6))
    assert not parallel._PRESTARTED
    workers = {pid for _, pid in out if pid != os.getpid()}
    assert workers and workers <= started  # the prestarted pool's worker did them


def test_an_unused_prestarted_pool_is_discarded():
    parallel.prestart(2)
    parallel.prestart(1)  # one job: no worker, nothing started
    assert list(parallel._PRESTARTED) == [1]
    parallel.discard_prestarted()
    assert not parallel._PRESTARTED
    assert list(parallel.ordered_map(_item_and_pid, [3], 2)) == [(3, os.getpid())]


def test_quick_items_are_not_held_up_by_a_starting_worker():
    t = time.perf_counter()
    out = list(parallel.ordered_map(_item_and_pid, list(range(5)), 2))
    assert [i for i, _ in out] == list(range(5))
    assert all(pid == os.getpid() for _, pid in out)  # all done here before the worker was up
    assert time.perf_counter() - t < 5


def _fails_on_three(item: int) -> int:
    if item == 3:
        raise ValueError("item 3")
    return item


def test_a_failing_item_raises_in_order_and_nothing_hangs():
    import pytest

    got = []
    with pytest.raises(ValueError, match="item 3"):
        for r in parallel.ordered_map(_fails_on_three, list(range(8)), 2):
            got.append(r)
    assert got == [0, 1, 2]  # every item before the failed one, in order


def test_no_item_is_claimed_far_ahead_of_the_one_due():
    from concurrent.futures import ThreadPoolExecutor

    claimed = []

    def record(item: int) -> int:
        claimed.append(item)
        return item

    got = []
    with ThreadPoolExecutor(1) as pool:
        ready = [pool.submit(int)]  # the worker's warm-up
        for r in parallel._Dispatch(record, list(range(60)), 2, pool, ready).results():
            time.sleep(0.002)  # a slow consumer: the worker would run ahead without the bound
            assert max(claimed) - r <= 3 * 2
            got.append(r)
    assert got == list(range(60)) and sorted(claimed) == list(range(60))  # each item once


def test_a_scan_of_few_blocks_stays_in_one_process():
    from cdof.scan_blocks import MIN_PARALLEL_BLOCKS, local_jobs

    assert local_jobs(4, MIN_PARALLEL_BLOCKS - 1) == 1
    assert local_jobs(4, MIN_PARALLEL_BLOCKS) == 4
    assert local_jobs(1, 100) == 1
