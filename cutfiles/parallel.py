"""One forked helper process for the independent halves of a cut job.

A cut job has work that does not wait for the nesting (the hinge layer), work
split by parts (their marks) and work beside the DXF writing (the previews).
:func:`worker` forks one process that inherits the job's state (so nothing
big is pickled on the way in) and runs module-level functions on it; their
results come back pickled. Where ``fork`` is missing or there is one CPU,
``submit`` is None and the caller does the work itself: the results are the
same bytes either way.
"""

from __future__ import annotations

import contextlib
import os
from typing import Any, Callable, Iterator, Optional

_STATE: Any = None


def state() -> Any:
    """The state the worker was forked with (inside a worker's function)."""
    return _STATE


@contextlib.contextmanager
def worker(job_state: Any, enabled: bool = True) -> Iterator[Optional[Callable[..., Any]]]:
    """Yield ``submit(fn, *args) -> Future`` of one process forked with ``job_state``, or None.

    The process is forked at the first ``submit`` (``job_state`` is set before),
    and joined when the block ends (pending work cancelled on an error).
    """
    import multiprocessing

    global _STATE
    if not enabled or (os.cpu_count() or 1) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        yield None
        return
    from concurrent.futures import ProcessPoolExecutor

    _STATE = job_state
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))
    try:
        yield pool.submit
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _STATE = None
