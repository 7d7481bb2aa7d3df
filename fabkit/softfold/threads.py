"""BLAS thread control for the solver loops of soft folding."""

from __future__ import annotations

from functools import lru_cache


def single_threaded_blas():
    """A context limiting BLAS to one thread.

    Soft folding makes many short BLAS calls (supernodal triangular solves,
    dot products of a few 100,000 entries) where waking a second thread
    costs more than it saves. The ``threadpoolctl`` controller is made once
    (a use then costs ~20 us).
    """
    return _controller().limit(limits=1, user_api="blas")


@lru_cache(maxsize=1)
def _controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()
