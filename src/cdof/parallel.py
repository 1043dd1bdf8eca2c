"""Worker processes for cdof's parallel commands (``check A B ... --jobs N``, ``scan --jobs N``).

Processes, not threads: the analysis holds the GIL in Python and Pinocchio code.
Workers are started with the ``spawn`` method (a fresh interpreter each, no state
copied from the parent: safe with Pinocchio's and the BLAS's own threads and locks,
and the same on Linux, macOS and Windows). Every worker runs its BLAS / OpenMP on one
thread, so ``N`` jobs use ``N`` cores and the small matrices of the analysis give the
same bits in every process.

Example:
    >>> resolve_jobs(3)
    3
    >>> resolve_jobs(None) == resolve_jobs(0) == default_jobs()
    True
"""

from __future__ import annotations

import os
from typing import Any, Callable, Iterator, Sequence

from .errors import InputError

#: Environment variables that set the thread count of the BLAS / OpenMP runtimes.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS")


def default_jobs() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def resolve_jobs(jobs: int | None) -> int:
    """``jobs`` checked (a positive integer), or :func:`default_jobs` when None or 0.

    Raises:
        InputError: ``jobs`` is not a whole number, or is negative.
    """
    if jobs is None or (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs == 0):
        return default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"--jobs must be a whole number of processes (0: every core), got {jobs!r}")
    return jobs


def _one_thread() -> None:
    """Worker initializer: one BLAS / OpenMP thread (set before numpy is imported there)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"


def process_pool(jobs: int):
    """A :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` spawned workers."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_one_thread)


#: Pools started ahead of their :func:`ordered_map` by :func:`prestart`, by number of workers.
_PRESTARTED: dict[int, Any] = {}


def prestart(jobs: int, warm: Callable[[Any], Any] | None = None, arg: Any = None) -> None:
    """Start the ``jobs - 1`` workers of a coming :func:`ordered_map` now, so that their
    interpreters start while this process prepares the work; each first runs
    ``warm(arg)`` (a module-level function: imports, a model read into the worker's
    cache). Nothing for ``jobs <= 1``. The next :func:`ordered_map` with as many workers
    uses the pool; :func:`discard_prestarted` stops one that was not used."""
    workers = jobs - 1
    if workers < 1 or workers in _PRESTARTED:
        return
    _PRESTARTED[workers] = _started(workers, warm, arg)


def _started(workers: int, warm: Callable[[Any], Any] | None = None, arg: Any = None) -> tuple[Any, list]:
    """A pool of ``workers`` being spawned, and one warm-up task per worker (``warm(arg)``,
    or nothing but the start): its futures say when a worker is ready."""
    pool = process_pool(workers)
    # a worker is spawned for each task that finds none idle
    futures = [pool.submit(warm, arg) if warm is not None else pool.submit(_one_thread) for _ in range(workers)]
    return pool, futures


def discard_prestarted() -> None:
    """Stop the workers of a :func:`prestart` that no :func:`ordered_map` used."""
    while _PRESTARTED:
        _, (pool, _) = _PRESTARTED.popitem()
        pool.shutdown(wait=False, cancel_futures=True)


def ordered_map(fn: Callable[[Any], Any], items: Sequence[Any], jobs: int) -> Iterator[Any]:
    """``fn(item)`` for every item, yielded in the order of ``items``, on ``jobs`` processes:
    this one and ``jobs - 1`` workers.

    With ``jobs == 1`` (or a single item) everything runs in this process, with no
    pool started. Otherwise each worker, once started, takes the next unclaimed item
    as soon as it is free, and this process computes the next unclaimed item itself
    whenever the result due next is not ready (the first item is always its own: the
    workers are still starting; :func:`prestart` starts them earlier); see
    :class:`_Dispatch`. ``fn`` must be a module-level function (it is pickled by name)
    and a pure function of its item: where an item is computed does not change its
    result. No item is claimed more than ``3 * jobs`` places ahead of the one due.
    """
    items = list(items)
    if jobs <= 1 or len(items) <= 1:
        for item in items:
            yield fn(item)
        return
    workers = min(jobs - 1, len(items) - 1)
    pool, ready = _PRESTARTED.pop(workers, None) or _started(workers)
    discard_prestarted()  # one of another size is of no use now
    with pool:
        yield from _Dispatch(fn, items, jobs, pool, ready).results()


class _Dispatch:
    """The items of one :func:`ordered_map`, handed out one at a time.

    Each worker has one item at a time, from the moment it has started (its warm-up
    task done): when it finishes one, the pool's result thread hands it the next
    unclaimed item at once (a future's done-callback), so a worker never waits for this
    process, which may be busy with an item of its own, and this process never waits
    for a worker still starting. This process takes the next unclaimed item whenever
    the result due next is not ready, and waits only when every item is claimed. No
    item is claimed more than ``3 * jobs`` places ahead of the next one due (bounded
    memory); a worker stopped by that bound is handed an item again as the results
    are yielded.
    """

    def __init__(self, fn: Callable[[Any], Any], items: list, jobs: int, pool: Any, warm_ups: list):
        import threading

        self.fn, self.items, self.pool = fn, items, pool
        self.n, self.ahead = len(items), 3 * jobs
        self.lock = threading.RLock()  # a callback may run at once, inside _hand_out
        self.next_claim = self.next_yield = 0
        self.futures: dict[int, Any] = {}
        self.mine: dict[int, Any] = {}
        self.idle = 0  # workers ready for an item: each warm-up task done frees one
        self.closing = False
        self.warm_ups = warm_ups  # one future per worker: done when it has started

    def _claim(self) -> int | None:
        """The next unclaimed item within the bound (under the lock), or None."""
        if self.next_claim < self.n and self.next_claim - self.next_yield < self.ahead:
            self.next_claim += 1
            return self.next_claim - 1
        return None

    def _hand_out(self, _done: Any = None) -> None:
        """Give a worker its next item (as a done-callback: the worker that finished)."""
        with self.lock:
            if _done is not None:
                self.idle += 1
            while self.idle and not self.closing:
                i = self._claim()
                if i is None:
                    return
                try:
                    fut = self.pool.submit(self.fn, self.items[i])
                except RuntimeError:  # the pool is shutting down (an item failed)
                    return
                self.idle -= 1
                self.futures[i] = fut
                fut.add_done_callback(self._hand_out)

    def _compute(self, i: int) -> None:
        """Item ``i`` in this process; its failure is raised when it is due, as a worker's."""
        try:
            self.mine[i] = (self.fn(self.items[i]), None)
        except Exception as exc:  # noqa: BLE001  re-raised in order
            self.mine[i] = (None, exc)

    def results(self) -> Iterator[Any]:
        """The items' results in order (this process computing its share meanwhile)."""
        try:
            with self.lock:
                first = self._claim()  # this process takes the first item: the workers are still starting
            for fut in self.warm_ups:  # a worker gets items once it has started (its warm-up done)
                fut.add_done_callback(self._hand_out)
            assert first == 0
            self._compute(0)
            while self.next_yield < self.n:
                due = self.next_yield
                with self.lock:
                    fut = self.futures.get(due)
                    ready = due in self.mine or (fut is not None and fut.done())
                    mine = None if ready else self._claim()
                if mine is not None:
                    self._compute(mine)  # this process works too
                    continue
                if due in self.mine:
                    out, failure = self.mine.pop(due)
                    if failure is not None:
                        raise failure
                else:
                    out = self.futures[due].result()
                with self.lock:
                    self.futures.pop(due, None)
                    self.next_yield += 1
                self._hand_out()  # a worker held back by the bound may go on
                yield out
        finally:
            with self.lock:
                self.closing = True


__all__ = ["THREAD_VARIABLES", "default_jobs", "discard_prestarted", "ordered_map", "prestart", "process_pool",
           "resolve_jobs"]
