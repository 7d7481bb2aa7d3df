"""Analysis of rigid states: constraint Jacobian, residual, degrees of freedom, projection.

A *state* is given as a :class:`FoldedState` (its ``edges_foldAngle`` is used) or as
fold angles (E,) in radians, valley positive.
"""

from __future__ import annotations

from typing import Union

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import FabkitError, InputError
from fabkit.model import CreasePattern, FoldedState
from fabkit.rigid.linkage import linkage
from fabkit.rigid.positions import folded_state
from fabkit.rigid.solve import newton

StateLike = Union[FoldedState, ArrayLike]

SPARSE_FROM = 600
"""Smallest min(rows, columns) for which :func:`dof` tries the sparse count first
(a dense SVD of the 40 x 40 Miura-ori's 3,120 columns takes 8 s, the sparse count 0.05 s)."""

DENSE_LIMIT = 4000
"""Largest min(rows, columns) for which :func:`dof` may use a dense SVD."""

NULLITY_LIMIT = 512
"""Most degrees of freedom :func:`dof` counts beyond the dense size."""

BLOCK = 16
"""Vectors per block of :func:`sparse_nullity`'s subspace iteration."""

CHECK_NULLITY = 64
"""Most degrees of freedom ``fabkit check`` counts unasked beyond the dense size."""

CHECK_LIMIT = 50_000
"""Largest min(rows, columns) for which ``fabkit check`` finds the DOF unasked
(a 150 x 150 Miura-ori, 44,700 columns: 0.7 s more)."""


def _angles(cp: CreasePattern, state: StateLike) -> NDArray[np.float64]:
    if isinstance(state, FoldedState):
        if state.crease_pattern is not cp and state.crease_pattern.num_edges != cp.num_edges:
            raise InputError("the state belongs to another crease pattern")
        return np.asarray(state.edges_foldAngle, dtype=np.float64)
    a = np.asarray(state, dtype=np.float64)
    if a.shape != (cp.num_edges,):
        raise InputError(f"fold angles have shape {a.shape}, expected ({cp.num_edges},)")
    return a


def constraint_jacobian(cp: CreasePattern, state: StateLike, *, rigid_facets: bool = False) -> sp.csr_matrix:
    """The constraint Jacobian ``C`` (m, n) at a state.

    Rows: 3 per interior (or glued) vertex, its loop's rotation vector, then 6 per
    hole. Columns: the linkage's variables (``linkage(cp).variable_edges``). At a
    closed state, column ``e`` in the rows of vertex ``v`` is the folded direction of
    hinge ``e`` out of ``v`` (in the frame of one of ``v``'s faces).
    """
    lk = linkage(cp, rigid_facets)
    return lk.evaluate(lk.to_variables(_angles(cp, state)), True)[1]


def residual(cp: CreasePattern, state: StateLike, *, rigid_facets: bool = False) -> NDArray[np.float64]:
    """Closure residual (m,) of a state: zero exactly when every loop closes."""
    lk = linkage(cp, rigid_facets)
    return lk.residual(lk.to_variables(_angles(cp, state)))


def dof(
    cp: CreasePattern, state: StateLike, tol: float = 1e-8, *, rigid_facets: bool = False, limit: int = NULLITY_LIMIT
) -> int:
    """Infinitesimal degrees of freedom at a state: ``n - rank(C)``.

    The rank counts singular values of ``C`` above ``tol`` times the largest
    (``C``'s columns are unit directions, so the largest is of order 1).
    :func:`sparse_nullity` from ``min(m, n) >= SPARSE_FROM``; a dense SVD below,
    or where the sparse count stops at ``limit`` and ``min(m, n) <= DENSE_LIMIT``.
    At a generic closed state this is the DOF of the motion; at singular states
    (the flat sheet) it is the larger first-order DOF.

    A pattern of several sheets (:mod:`fabkit.rigid.sheets`) has the sum of its
    sheets' DOF.

    Raises:
        FabkitError: beyond the dense size, more than ``limit`` DOF.
    """
    from fabkit.rigid.sheets import split_sheets

    sheets = split_sheets(cp)
    if len(sheets) > 1:
        angles = _angles(cp, state)
        return sum(
            dof(sh.crease_pattern, angles[sh.edges], tol, rigid_facets=rigid_facets, limit=limit) for sh in sheets
        )
    J = constraint_jacobian(cp, state, rigid_facets=rigid_facets)
    m, n = J.shape
    if n == 0:
        return 0
    if m == 0:
        return n
    if min(m, n) >= SPARSE_FROM:
        try:
            return sparse_nullity(J, tol, limit=limit)
        except FabkitError:
            if min(m, n) > DENSE_LIMIT:
                raise
    s = np.linalg.svd(J.toarray(), compute_uv=False)
    return int(n - (s > tol * s[0]).sum())


def sparse_nullity(J: sp.spmatrix, tol: float = 1e-8, *, limit: int = NULLITY_LIMIT, seed: int = 0) -> int:
    """Number of singular values of a sparse ``J`` (m, n) at most ``tol`` times a bound on the largest.

    Block inverse (subspace) iteration with ``(J^T J + delta I)^-1``, one sparse
    LU: null directions grow by ``1/delta`` a step, the others by
    ``1/(lambda + delta)``, so a block of ``b`` random vectors catches a null
    space of dimension ``d < b``, multiplicities and all, in a few steps
    (Lanczos finds one copy of a repeated eigenvalue at a time, and crawled
    for minutes through the flat Miura's 298 zero modes). Null vectors found
    are locked and the next block is kept orthogonal to them. The
    count is taken on singular values of ``J X`` (``X`` orthonormal), not on
    eigenvalues of ``J^T J``, whose rounding (``eps ||J||^2``) exceeds
    ``(tol ||J||)^2``. The first block is ``n - m + BLOCK`` wide (``d >= n - m``),
    the next ones ``BLOCK`` (wider ones overshoot: 2.0 s against 0.5 s for the
    flat 70 x 70 Miura's 138).

    Raises:
        FabkitError: more than ``limit`` null directions.
    """
    import scipy.sparse.linalg as spla

    m, n = J.shape
    J = sp.csr_matrix(J)
    # ||J||_1 ||J||_inf bounds ||J||_2^2 from above, within a small factor here (unit columns, a
    # few per row); Lanczos for the exact norm took 14 s at 45k columns
    scale = float(np.sqrt(spla.norm(J, 1) * spla.norm(J, np.inf)))
    if scale == 0.0:
        return n
    if n - m > limit:
        raise FabkitError(f"at least {n - m} degrees of freedom (C is {m} x {n}), more than the {limit} counted")
    delta = 1e-12 * scale**2  # far above the rounding of J^T J (eps scale^2), far below its gaps
    lu = spla.splu((J.T @ J + delta * sp.identity(n)).tocsc())
    rng = np.random.default_rng(seed)
    locked = np.zeros((n, 0))
    b = min(max(n - m, 0) + BLOCK, limit + 1, n)
    while True:
        Y = rng.standard_normal((n, b))
        counts: list[int] = []
        for _ in range(12):
            Y = lu.solve(Y)
            Y -= locked @ (locked.T @ Y)
            Y = np.linalg.qr(Y)[0]
            # vt (b, b) rows by decreasing sigma; a J @ Y with fewer rows than columns has b - m zeros more
            _, sigma, vt = np.linalg.svd(J @ Y, full_matrices=m < b)
            sigma = np.concatenate([sigma, np.zeros(b - len(sigma))])
            counts.append(int((sigma <= tol * scale).sum()))
            if len(counts) >= 2 and counts[-1] == counts[-2]:
                break
        found = counts[-1]
        if found:
            locked = np.hstack([locked, Y @ vt[b - found :].T])  # the right singular vectors of the smallest
        total = locked.shape[1]
        if total > limit:
            raise FabkitError(
                f"more than {limit} degrees of freedom at this state (C is {m} x {n}); "
                f"min(m, n) <= {DENSE_LIMIT} takes a dense SVD"
            )
        if found < b or total == n:
            return total
        b = min(BLOCK, limit + 1 - total, n - total)


def project(
    cp: CreasePattern, fold_angles: ArrayLike, *, rigid_facets: bool = False, tol: float = 1e-12
) -> FoldedState:
    """The closed state that minimum-norm Newton steps reach from ``fold_angles`` (E,).

    Useful to find a generic folded state of a multi-DOF pattern. Raises
    :class:`InputError` when the iteration does not converge.
    """
    lk = linkage(cp, rigid_facets)
    x = lk.to_variables(_angles(cp, fold_angles))
    x, _, err, _ = newton(lk.evaluate, x, None, tol=tol, max_iter=50)
    if not np.isfinite(err):
        raise InputError("Newton projection onto the rigid constraints did not converge from these angles")
    return folded_state(cp, lk.to_edges(x), rigid_facets=rigid_facets)
