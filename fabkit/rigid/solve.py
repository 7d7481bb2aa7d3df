"""Pseudo-inverse steps on the constraint Jacobian, Newton projection.

``C`` (m, n) is rank-deficient at every state (its null space is the motion) and
badly so at the flat state; its rows are redundant on quad meshes (rank n - 1 of
3 V_in rows on a Miura-ori). Its pseudo-inverse is applied through one sparse
factorisation of a regularised Gram matrix, ``C^T C + eps I`` (n x n) or
``C C^T + eps I`` (m x m), whichever is smaller; ``eps`` is ``1e-10`` of the mean
diagonal, so directions with singular values far above ``1e-5`` are resolved exactly
and the rest are damped (Levenberg-Marquardt).

The factorisation (:data:`BACKEND`) is CHOLMOD's simplicial LDL^T where scikit-sparse
is installed: it forms the Gram matrix from ``C`` itself, and its AMD analysis is done
once per linkage (the pattern of ``C`` is the same at every state), so a step pays only
the numeric factorisation: 4-5x SuperLU's time on a 40 x 40 Miura-ori, 3x on 150 x 150.
Without it QDLDL (LDL^T with AMD; a wheel, among fabkit's dependencies) is nearly as fast
(a 40 x 40 fold 0.34 s against CHOLMOD's 0.27 s and SuperLU's 0.62 s); SuperLU (minimum
degree on ``A + A^T``, symmetric mode) is the last resort, always there.

A motion step factorises once, at its predicted point. The corrector's later
iterations use the exact Jacobian of the current point, solved by conjugate
gradients preconditioned with that factorisation, only as accurately as the outer
error needs (inexact Newton): a stale factorisation used directly (chord Newton)
stalls, because redundant rows leave part of the residual outside its range. The next
step's tangent reuses the factorisation too. Reusing it for the next step's corrector
as well does not pay: measured on Miura-ori, a factorisation one step old needs 15-20
conjugate-gradient iterations where a fresh one needs 3, more than a CHOLMOD
refactorisation costs at 40 x 40 and as much at 150 x 150.
"""

from __future__ import annotations

import math
import os

import numpy as np
from numpy.typing import NDArray
import scipy.sparse as sp

EPS_RELATIVE = 1e-10

INEXACT = 1e-4
"""A corrector step solved iteratively is accurate to ``INEXACT * tol / error`` (relative), at
least :attr:`GramSolver.inner_tol`: enough to bring the error under ``tol`` in one step (the
normal equations' residual understates the constraints' on large sheets: at 1e-2, 150 x 150
Miura-ori steps took 125 Newton iterations and 57 factorisations for 50 steps; at 1e-4, 107
and 52)."""

ITERATIVE_DAMPING = 1e-2
"""The iterative (conjugate-gradient) solves damp by this share of ``eps`` only: a corrector's
later steps then converge past the damping's bias (``eps / sigma^2`` in directions of small
singular value ``sigma``, which held 40% of the steps of a 100 x 100 Miura-ori at 1.5e-12, just
above the tolerance, for a third iteration); the factorisation keeps ``eps`` for the singular
flat state, and the conjugate gradients never excite the null space (``J^T r`` has none of it)."""

JACOBIAN_AHEAD = 1e2
"""Newton evaluates the next Jacobian with the residual when ``JACOBIAN_AHEAD * err**2 > tol``
(the next iterate is not expected to converge), saving a second pass over the loops."""

BACKEND = os.environ.get("FABKIT_RIGID_BACKEND", "auto")
"""Sparse factorisation of the Gram matrix: ``"cholmod"`` (SuiteSparse CHOLMOD through
scikit-sparse: simplicial LDL^T, its fill-reducing analysis done once per sparsity pattern
and reused), ``"qdldl"`` (QDLDL's LDL^T with AMD, a wheel among fabkit's dependencies:
about CHOLMOD's speed, its analysis redone per factorisation), ``"superlu"`` (scipy's
SuperLU in symmetric mode, 2-5x slower) or ``"auto"`` (default; environment
``FABKIT_RIGID_BACKEND``): the first of these that imports."""

BACKENDS = ("cholmod", "qdldl", "superlu")


def backend() -> str:
    """The factorisation in use: ``"cholmod"``, ``"qdldl"`` or ``"superlu"`` (see :data:`BACKEND`)."""
    if BACKEND not in BACKENDS + ("auto",):
        raise RuntimeError(f"BACKEND is {BACKEND!r}; use one of auto, {', '.join(BACKENDS)}")
    for name in BACKENDS if BACKEND == "auto" else (BACKEND,):
        if name == "superlu" or _module(name) is not None:
            return name
    raise RuntimeError(f"BACKEND is {BACKEND!r} but it does not import (scikit-sparse for cholmod)")


_MODULES: dict = {}  # backend name -> module or None, imported on first use


def _module(name: str):
    if name not in _MODULES:
        try:
            if name == "cholmod":
                from sksparse import cholmod as module
            else:
                import qdldl as module
        except Exception:  # noqa: BLE001 - absent, or built against another numpy (ValueError)
            module = None
        _MODULES[name] = module
    return _MODULES[name]


def _cholmod_module():
    return _module("cholmod")


_ANALYSES: dict = {}  # CHOLMOD symbolic factors by sparsity pattern (a few motions' worth)
_MAX_ANALYSES = 8


_KEYS: dict = {}  # id(indptr), id(indices) -> (indptr, indices, key): a linkage's pattern arrays, hashed once


def _pattern_key(a: sp.spmatrix) -> tuple:
    """A key of the sparsity pattern of compressed ``a``: its shape and index arrays' hashes, computed
    once per pair of index arrays (a linkage's Jacobians all share theirs; the arrays are held here,
    so their ids stay theirs)."""
    known = _KEYS.get((id(a.indptr), id(a.indices)))
    if known is not None and known[0] is a.indptr and known[1] is a.indices and known[2][0] == a.shape:
        return known[2]
    key = (a.shape, hash(a.indptr.tobytes()), hash(a.indices.tobytes()))
    if len(_KEYS) >= 4 * _MAX_ANALYSES:
        _KEYS.pop(next(iter(_KEYS)))
    _KEYS[(id(a.indptr), id(a.indices))] = (a.indptr, a.indices, key)
    return key


class _Cholmod:
    """CHOLMOD LDL^T of ``A A^T + beta I`` (A (k, l) CSC); ``solve(b)`` with b (k,)."""

    def __init__(self, a: sp.csc_matrix, beta: float) -> None:
        cholmod = _cholmod_module()
        if not a.has_sorted_indices:
            a = a.sorted_indices()
        key = _pattern_key(a)
        symbolic = _ANALYSES.get(key)
        if symbolic is None:
            symbolic = cholmod.analyze_AAt(a, mode="simplicial", ordering_method="amd")
            if len(_ANALYSES) >= _MAX_ANALYSES:
                _ANALYSES.pop(next(iter(_ANALYSES)))
            _ANALYSES[key] = symbolic
        self._factor = symbolic.cholesky_AAt(a, beta=beta)

    def solve(self, b: NDArray) -> NDArray[np.float64]:
        return self._factor.solve_A(b)


class _Qdldl:
    """QDLDL's LDL^T of an SPD matrix given by its upper triangle (CSC); ``solve(b)``.

    A factorisation no solver uses any more (its owner is gone) is refactorised in place for a
    matrix of the same pattern (numeric only, the AMD analysis kept): 30% cheaper than anew.
    """

    _free: dict = {}  # pattern -> [(qdldl.Solver, weakref to the _Qdldl that used it)]

    def __init__(self, upper: sp.csc_matrix) -> None:
        import weakref

        key = (upper.shape, upper.nnz, hash(upper.indptr.tobytes()), hash(upper.indices.tobytes()))
        pool = _Qdldl._free.setdefault(key, [])
        if len(_Qdldl._free) > _MAX_ANALYSES:
            _Qdldl._free.pop(next(iter(_Qdldl._free)))
        for k, (solver, owner) in enumerate(pool):
            if owner() is None:  # nobody holds it: refactorise in place
                solver.update(upper, upper=True)
                pool[k] = (solver, weakref.ref(self))
                break
        else:
            solver = _module("qdldl").Solver(upper, upper=True)
            if len(pool) < 4:
                pool.append((solver, weakref.ref(self)))
        self._solver = solver

    def solve(self, b: NDArray) -> NDArray[np.float64]:
        return self._solver.solve(b)


def factorise_gram(jacobian: sp.csr_matrix, normal: bool, eps: float, transposed: sp.spmatrix | None = None):
    """A factorisation (an object with ``solve(b)``) of ``J^T J + eps I`` (``normal``) or
    ``J J^T + eps I``, by :func:`backend`.

    CHOLMOD forms the product itself from ``J``, whose pattern is the same at every state of
    a linkage, so its fill-reducing analysis (AMD) is done once and reused; QDLDL (its upper
    triangle) and SuperLU (also when the others refuse the matrix) factor the Gram matrix
    that scipy forms.
    """
    name = backend()
    if name == "cholmod":
        if normal:  # the transpose of a CSR is a CSC view (given, or made here)
            a = jacobian.T if transposed is None else transposed
        else:
            a = jacobian.tocsc()
        try:
            return _Cholmod(a if isinstance(a, sp.csc_matrix) else sp.csc_matrix(a), eps)
        except Exception:  # noqa: BLE001 - CholmodError (not positive definite): SuperLU decides
            pass
    gram = (jacobian.T @ jacobian) if normal else (jacobian @ jacobian.T)
    matrix = gram + eps * sp.identity(gram.shape[0], format="csr")
    if name == "qdldl":
        try:
            return _Qdldl(sp.triu(matrix, format="csc"))
        except Exception:  # noqa: BLE001 - a zero pivot: SuperLU decides
            pass
    import scipy.sparse.linalg as spla

    return spla.splu(
        matrix.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    )


class GramSolver:
    """Minimum-norm solves with the Jacobian ``J`` (m, n) of the current state.

    The regularised Gram matrix is solved directly when its factorisation is of
    this ``J``; otherwise by conjugate gradients preconditioned with the
    factorisation of an earlier Jacobian (:meth:`rebind`), which stays exact (no
    chord-Newton stall on redundant constraints) at the price of a few triangular
    solves. ``iterations`` counts the inner iterations of the last solve; a
    caller refactorises when they grow (:attr:`stale`).
    """

    max_inner = 25
    factorizations = 0  # process-wide count, for benchmarks
    inner_tol = 1e-7  # relative; Newton's outer check enforces the real tolerance

    def __init__(self, jacobian: sp.csr_matrix) -> None:
        self.J = jacobian.tocsr()
        self.JT = _transposed(self.J)
        self.J_factored, self.JT_factored = self.J, self.JT
        m, n = self.J.shape
        self.m, self.n = m, n
        self.normal = n <= m  # factor J^T J (n x n), else J J^T (m x m)
        size = n if self.normal else m
        J = self.J if self.J.has_canonical_format else self.J.copy()
        J.sum_duplicates()
        trace = _dot(J.data, J.data)  # the Gram matrix's trace
        self.eps = EPS_RELATIVE * max(trace / size if size else 1.0, 1e-300)
        self._lu = None
        self.exact = True
        self.iterations = 0
        self.worst_iterations = 0
        self._column_cache: dict = {}  # factorisation solves of unit columns, shared by rebinds
        if size:
            GramSolver.factorizations += 1
            self._lu = factorise_gram(self.J, self.normal, self.eps, self.JT)

    # ------------------------------------------------------------ rebinding
    def rebind(self, jacobian: sp.csr_matrix) -> "GramSolver":
        """A solver for a new Jacobian of the same shape, preconditioned by this factorisation."""
        other = object.__new__(GramSolver)
        other.__dict__.update(self.__dict__)
        other.J = jacobian.tocsr()
        other.JT = _transposed(other.J)
        other.exact = False
        other.iterations = 0
        return other

    @property
    def stale(self) -> bool:
        """Whether the preconditioner has drifted far enough to refactorise."""
        return self.worst_iterations > 8

    # -------------------------------------------------------------- kernels
    def _precond(self, b: NDArray) -> NDArray:
        return self._lu.solve(b) if self._lu is not None else b / self.eps

    def _gram(self, y: NDArray) -> NDArray:
        """The Gram matrix the iterative solves invert, damped by ``ITERATIVE_DAMPING * eps``."""
        eps = ITERATIVE_DAMPING * self.eps
        if self.normal:
            return self.JT @ (self.J @ y) + eps * y
        return self.J @ (self.JT @ y) + eps * y

    def _solve(self, b: NDArray, column: NDArray | None = None, rtol: float | None = None) -> NDArray:
        """Solve ``(G + c c^T) y = b`` (G the regularised Gram of this J; c optional); by
        conjugate gradients to relative residual ``rtol`` (default :attr:`inner_tol`) when
        the factorisation is of another Jacobian."""
        if self._lu is None:
            return np.zeros_like(b)
        if self.exact:
            if column is None:
                return self._lu.solve(b)
            key = int(np.argmax(column))
            if key not in self._column_cache and isinstance(self._lu, _Cholmod):
                # both right-hand sides in one pass over the factor (the same numbers as one by one)
                both = self._lu.solve(np.column_stack([b, column]))
                y = np.ascontiguousarray(both[:, 0])
                z = self._column_cache[key] = np.ascontiguousarray(both[:, 1])
            else:
                y = self._lu.solve(b)
                z = self._solved_column(column)
            return y - z * (_dot(column, y) / (1.0 + _dot(column, z)))
        if column is None:
            apply = self._gram
            precond = self._precond
        else:
            zc = self._solved_column(column)
            sc = 1.0 + _dot(column, zc)
            apply = lambda y: self._gram(y) + column * _dot(column, y)  # noqa: E731
            precond = lambda r: (lambda q: q - zc * (_dot(column, q) / sc))(self._precond(r))  # noqa: E731
        return self._pcg(apply, precond, b, self.inner_tol if rtol is None else max(rtol, self.inner_tol))

    def _solved_column(self, column: NDArray) -> NDArray:
        """The factorisation's solve of a unit ``column`` (n,), kept for later iterations."""
        key = int(np.argmax(column))
        z = self._column_cache.get(key)
        if z is None:
            z = self._column_cache[key] = self._precond(column)
        return z

    def _pcg(self, apply, precond, b: NDArray, rtol: float) -> NDArray:
        norm_b = math.sqrt(_dot(b, b))
        y = np.zeros_like(b)
        if norm_b == 0.0:
            return y
        r = b.copy()
        z = precond(r)
        d = z.copy()
        rz = _dot(r, z)
        it = 0
        for it in range(1, self.max_inner + 1):
            if math.sqrt(_dot(r, r)) <= rtol * norm_b:
                it -= 1
                break
            q = apply(d)
            alpha = rz / _dot(d, q)
            y += alpha * d
            r -= alpha * q
            z = precond(r)
            rz_new = _dot(r, z)
            d = z + (rz_new / rz) * d
            rz = rz_new
        self.iterations = it
        self.worst_iterations = max(self.worst_iterations, it)
        return y

    # ----------------------------------------------------------- operations
    def min_norm(
        self, r: NDArray, extra: tuple[int, float] | None = None, rtol: float | None = None
    ) -> NDArray[np.float64]:
        """``delta`` (n,) of least norm with ``J delta = r`` (least squares), and with
        ``delta[c] = g`` as one more equation when ``extra = (c, g)``. ``rtol``: the relative
        accuracy enough for the caller (inexact Newton), where the solve is iterative."""
        if self.m == 0 and extra is None:
            return np.zeros(self.n)
        if self.normal:
            b = self.JT @ r if self.m else np.zeros(self.n)
            if extra is None:
                return self._solve(b, None, rtol)
            c, g = extra
            e = _unit(self.n, c)
            return self._solve(b + g * e, e, rtol)
        if extra is None:
            return self.JT @ self._solve(r, None, rtol)
        # bordered Gram [[K, J e], [e^T J^T, 1]]: eliminate the extra multiplier
        c, g = extra
        je = np.asarray(self.J[:, [c]].todense()).ravel()
        lam = self._solve(r)
        y = self._solve(je)
        s = 1.0 + self.eps - _dot(je, y)
        mu = (g - _dot(je, lam)) / s
        out = self.JT @ (lam - y * mu)
        out[c] += mu
        return out

    def project(self, v: NDArray) -> NDArray[np.float64]:
        """``(I - J^+ J) v``: the part of ``v`` (n,) that moves no constraint."""
        if self.m == 0:
            return np.array(v, dtype=np.float64)
        return v - self.min_norm(self.J @ v)

    def project_factored(self, v: NDArray) -> NDArray[np.float64]:
        """:meth:`project` with the factorised Jacobian (direct solves only)."""
        if self.m == 0 or self._lu is None:
            return np.array(v, dtype=np.float64)
        J, JT = self.J_factored, self.JT_factored
        if self.normal:
            return v - self._lu.solve(JT @ (J @ v))
        return v - JT @ self._lu.solve(J @ v)

    def multipliers(self, v: NDArray) -> NDArray[np.float64]:
        """``lambda`` (m,) with ``J^T lambda`` the part of ``v`` (n,) the constraints remove."""
        if self.m == 0:
            return np.zeros(0)
        if self.normal:
            return self.J @ self._solve(v)
        return self._solve(self.J @ v)


def _transposed(jacobian: sp.csr_matrix) -> sp.csc_matrix:
    """``J^T`` as a CSC view of CSR ``J``; sorted (flagged, not scanned) when ``J`` is flagged canonical."""
    out = jacobian.T
    if getattr(jacobian, "_has_canonical_format", False):
        out.has_sorted_indices = True  # J's rows sorted: the columns of J^T are
    return out


def _dot(a: NDArray, b: NDArray) -> float:
    """``a . b`` of two vectors, by numpy's own loop: BLAS ``ddot`` goes multi-threaded on long
    vectors, and its threads spinning after each call doubled a 40 x 40 fold's CPU time."""
    return float(np.einsum("i,i->", a, b))


def _unit(n: int, i: int) -> NDArray[np.float64]:
    e = np.zeros(n)
    e[i] = 1.0
    return e


def newton(
    evaluate,
    x: NDArray,
    solver: GramSolver | None,
    *,
    tol: float,
    max_iter: int = 12,
    extra: tuple[int, float] | None = None,
) -> tuple[NDArray[np.float64], int, float, GramSolver | None]:
    """Gauss-Newton onto ``residual(x) = 0`` (and ``x[c] = g`` for ``extra = (c, g)``).

    ``evaluate(x, jacobian)`` returns (residual, Jacobian or None). The Jacobian is
    factorised at the starting point unless ``solver`` is given; later iterations use
    the Jacobian at the current point, solved by conjugate gradients preconditioned
    with that factorisation (refactorised if it goes stale).

    Returns the point, the iterations used, the final max-norm error (inf when the
    iteration diverged or stalled) and the solver of the last Jacobian.
    """
    x = np.array(x, dtype=np.float64)
    prev = np.inf
    r, jac = evaluate(x, True)
    for it in range(max_iter + 1):
        err = float(np.abs(r).max(initial=0.0))
        gap = 0.0 if extra is None else extra[1] - x[extra[0]]
        total = max(err, abs(gap))
        if total <= tol and solver is not None:
            return x, it, total, solver
        if not np.isfinite(total) or it == max_iter or (it >= 3 and total > 0.5 * prev):
            break
        if jac is None:
            r, jac = evaluate(x, True)
        if solver is None or solver.stale:
            solver = GramSolver(jac)
        else:
            solver = solver.rebind(jac)
        if total <= tol:
            return x, it, total, solver
        prev = total
        # inexact Newton: a step need only be as accurate as the tolerance asks of this error
        x = x - solver.min_norm(r, None if extra is None else (extra[0], -gap), INEXACT * tol / total)
        # Newton contracts quadratically: the Jacobian is needed next unless this error squared is tiny
        r, jac = evaluate(x, JACOBIAN_AHEAD * total * total > tol)
    return x, it, np.inf, solver
