"""MKL PARDISO's sparse symmetric factorisation, for matrices that keep one sparsity pattern.

A Newton solver factorises a new Hessian of the same pattern at every iteration:
:class:`SymmetricFactor` analyses the pattern (METIS ordering, symbolic
factorisation) once and then only refactorises numerically. Symmetric indefinite
matrices are factorised as ``P A P^T = L D L^T`` with Bunch-Kaufman pivoting and
tiny pivots perturbed (PARDISO's matrix type -2); the inertia (how many positive and
negative eigenvalues) comes with each factorisation.

MKL comes from the ``mkl`` wheel (extra ``pardiso``, in ``all``); :func:`available`
says whether it loads, and callers fall back to SciPy's SuperLU when it does not.
``FABKIT_MKL_RT`` names the ``libmkl_rt`` to load instead of the one in the
environment. MKL runs on its sequential layer: the processes that fork (cut
previews) must not inherit an OpenMP pool, and on a shared 2-core machine one thread
factorised faster than two (measured: 40 x 40 Miura Hessian, n = 5,031, 13 ms on one
thread, 32 ms on two under load).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
import sys
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

_SEQUENTIAL = 1
"""MKL_THREADING_SEQUENTIAL (mkl_service.h)."""

_SYMMETRIC_INDEFINITE, _SYMMETRIC_POSITIVE = -2, 2


class PardisoError(RuntimeError):
    """PARDISO returned an error code (a singular or a malformed matrix)."""


@lru_cache(maxsize=1)
def _library() -> ctypes.CDLL | None:
    """``libmkl_rt`` with its pardiso entry typed, on the sequential layer, or None."""
    named = os.environ.get("FABKIT_MKL_RT")
    candidates = [named] if named else []
    candidates += sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")), key=len)
    found = ctypes.util.find_library("mkl_rt")
    if found:
        candidates.append(found)
    for path in candidates:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        lib.MKL_Set_Threading_Layer.argtypes = [ctypes.c_int]
        lib.MKL_Set_Threading_Layer(_SEQUENTIAL)
        p_int = ctypes.POINTER(ctypes.c_int32)
        lib.pardiso.argtypes = [
            ctypes.c_void_p, p_int, p_int, p_int, p_int, p_int,  # pt maxfct mnum mtype phase n
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,  # a ia ja
            ctypes.c_void_p, p_int, ctypes.c_void_p, p_int,  # perm nrhs iparm msglvl
            ctypes.c_void_p, ctypes.c_void_p, p_int,  # b x error
        ]
        lib.pardiso.restype = None
        return lib
    return None


def available() -> bool:
    """Whether MKL PARDISO loads here (the ``mkl`` wheel, or ``FABKIT_MKL_RT``)."""
    return _library() is not None


def upper_gather(matrix: sp.csc_matrix) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.int64]]:
    """The upper triangle of a symmetric CSC matrix's pattern as zero-based CSR.

    Returns ``indptr`` (n+1,), ``indices`` (m,) and ``gather`` (m,): the upper CSR data of a
    matrix with ``matrix``'s pattern are ``data[gather]`` (the CSC of a symmetric matrix
    read as CSR is the same matrix; its entries with column >= row are the upper ones).
    The pattern must have sorted indices and every diagonal entry.
    """
    n = matrix.shape[0]
    rows = np.repeat(np.arange(n), np.diff(matrix.indptr))
    keep = matrix.indices >= rows
    counts = np.bincount(rows[keep], minlength=n)
    first = np.r_[0, np.cumsum(counts)[:-1]]
    if (counts == 0).any() or not np.array_equal(matrix.indices[keep][first], np.arange(n)):
        raise ValueError("the pattern lacks a diagonal entry or its indices are not sorted")
    indptr = np.r_[0, np.cumsum(counts)].astype(np.int32)
    return indptr, matrix.indices[keep].astype(np.int32), np.flatnonzero(keep)


class SymmetricFactor:
    """PARDISO factorisations of symmetric (n, n) matrices of one pattern.

    ``indptr``, ``indices``: the upper triangle's zero-based CSR pattern, diagonal
    included (see :func:`upper_gather`). ``positive_definite`` selects Cholesky (type 2)
    instead of Bunch-Kaufman LDL^T (type -2). After :meth:`factor`, ``inertia`` is
    (positive, negative) eigenvalue counts (type -2) and ``perturbed`` the pivots PARDISO
    perturbed (a nearly singular matrix).
    """

    def __init__(self, indptr: NDArray, indices: NDArray, *, positive_definite: bool = False) -> None:
        lib = _library()
        if lib is None:
            raise ImportError("MKL PARDISO is not installed: pip install 'fabkit[pardiso]' (the mkl wheel)")
        self._lib = lib
        self.n = len(indptr) - 1
        self.indptr = np.ascontiguousarray(indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(indices, dtype=np.int32)
        self.mtype = _SYMMETRIC_POSITIVE if positive_definite else _SYMMETRIC_INDEFINITE
        self._pt = np.zeros(64, dtype=np.int64)  # PARDISO's internal handle
        iparm = np.zeros(64, dtype=np.int32)
        iparm[0] = 1  # these settings, not all defaults
        iparm[1] = 2  # METIS nested dissection ordering
        iparm[7] = 0  # iterative refinement only after perturbed pivots (two steps)
        iparm[9] = 8  # perturb pivots below 1e-8 times the norm
        iparm[10] = 0  # no scaling
        iparm[12] = 0  # no weighted matching
        iparm[20] = 1  # Bunch-Kaufman 1x1 and 2x2 pivots
        iparm[34] = 1  # zero-based indices
        self._iparm = iparm
        self._data = np.zeros(len(self.indices))
        self._analysed = False
        self._factored = False
        self.factorizations = 0

    def _call(self, phase: int, b: NDArray | None = None, x: NDArray | None = None) -> None:
        err = ctypes.c_int32(0)
        one = ctypes.c_int32(1)
        nrhs = ctypes.c_int32(1)
        dummy = np.zeros(1)
        self._lib.pardiso(
            self._pt.ctypes.data, ctypes.byref(one), ctypes.byref(one), ctypes.byref(ctypes.c_int32(self.mtype)),
            ctypes.byref(ctypes.c_int32(phase)), ctypes.byref(ctypes.c_int32(self.n)),
            self._data.ctypes.data, self.indptr.ctypes.data, self.indices.ctypes.data,
            None, ctypes.byref(nrhs), self._iparm.ctypes.data, ctypes.byref(ctypes.c_int32(0)),
            (b if b is not None else dummy).ctypes.data, (x if x is not None else dummy).ctypes.data,
            ctypes.byref(err),
        )
        if err.value != 0:
            raise PardisoError(f"PARDISO phase {phase} failed with error {err.value}"
                               + (" (the matrix is singular or not positive definite)" if err.value == -4 else ""))

    def factor(self, data: NDArray[np.float64]) -> None:
        """Factorise the matrix whose upper-CSR data (m,) are ``data`` (the pattern's order)."""
        self._data[:] = data
        if not self._analysed:
            self._call(11)
            self._analysed = True
        self._factored = False
        self._call(22)
        self._factored = True
        self.factorizations += 1

    @property
    def inertia(self) -> tuple[int, int]:
        """(positive, negative) eigenvalues of the last matrix factorised (type -2)."""
        return int(self._iparm[21]), int(self._iparm[22])

    @property
    def perturbed(self) -> int:
        """Pivots perturbed in the last factorisation (0 for a well-posed matrix)."""
        return int(self._iparm[13])

    def solve(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        """A^-1 b (n,) with the last factorisation."""
        if not self._factored:
            raise PardisoError("solve before a successful factorisation")
        rhs = np.ascontiguousarray(b, dtype=np.float64)
        x = np.empty_like(rhs)
        self._call(33, rhs, x)
        return x

    def __del__(self) -> None:
        try:
            if self._analysed:
                self._call(-1)
        except Exception:  # pragma: no cover - interpreter shutdown
            pass
