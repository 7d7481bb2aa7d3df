"""BLAS thread control for solver loops (soft folding, the compliant solver)."""

from __future__ import annotations

from functools import lru_cache


def single_threaded_blas():
    """A context limiting BLAS to one thread.

    Soft folding and the compliant solver make many short BLAS calls
    (supernodal triangular solves, dot products of a few 100,000 entries)
    where waking a second thread costs more than it saves, and OpenBLAS's
    threads spin between calls (the compliant 70 x 70 Miura: twice the CPU
    time for the same wall time). The ``threadpoolctl`` controller is made once
    (a use then costs ~20 us).
    """
    return _controller().limit(limits=1, user_api="blas")


@lru_cache(maxsize=1)
def _controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()
