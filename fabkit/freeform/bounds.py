"""Fold-angle ranges and M/V signs as active-set inequalities of the constrained step.

A crease assigned ``M`` must keep a negative fold angle, ``V`` a positive one
(valley positive, as :func:`fabkit.freeform.constraints.fold_angles`), optionally
with ``|angle|`` within ``[margin, limit]``. Inequalities are not rows of ``C``;
an *active set* of them is: when a step would carry a crease past a bound, the
step is redone with that crease's fold angle held at the bound (an equality row
``rho_e - bound = 0`` of ``C`` for that step, :attr:`Options.angle_rows`). A held
bound is released at the start of a step when its multiplier says the drive pulls
the crease back inside: the step ``dX = dX0 - C^T lam`` with ``lam = (C C^T)^-1
(r + C dX0)``, a lower bound holds while ``lam <= 0``, an upper one while ``lam >= 0``
(KKT of ``min |dX - dX0|^2`` subject to ``C dX = -r`` and the inequality).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from fabkit.errors import InputError
from fabkit.freeform.constraints import System, fold_angles
from fabkit.freeform.mesh import FreeformMesh
from fabkit.freeform.solve import TOL, NotConverged, step

SLACK = 1e-12
"""A bound counts as violated beyond this (radians): the Newton tolerance."""


@dataclass(frozen=True)
class AngleBounds:
    """Inequalities ``lo <= rho <= hi`` on creases.

    Attributes:
        rows: (K,) rows of ``mesh.crease_quads`` (creases with two triangles).
        lo, hi: (K,) radians, ``lo < hi``.
    """

    rows: NDArray[np.int64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    def violated(self, rho: NDArray, slack: float = SLACK) -> NDArray[np.bool_]:
        """(K,) which bounds the fold angles ``rho`` (all creases, (K_all,)) break."""
        a = rho[self.rows]
        return (a < self.lo - slack) | (a > self.hi + slack)


def sign_bounds(mesh: FreeformMesh, *, margin: float = 0.0, limit: float = np.pi) -> AngleBounds:
    """M creases in ``[-limit, -margin]``, V in ``[margin, limit]``, U in ``[-limit, limit]``
    (U only when ``limit < pi``). ``margin`` and ``limit`` radians, ``0 <= margin < limit <= pi``.

    Raises:
        InputError: a margin or limit out of range.
    """
    if not (0.0 <= margin < limit <= np.pi):
        raise InputError(f"need 0 <= margin < limit <= pi, got margin {margin:g}, limit {limit:g}", where="bounds")
    kind = mesh.triangulated.edges_assignment[mesh.crease_edges]
    rows, lo, hi = [], [], []
    for r, k in enumerate(kind):
        if k == "M":
            rows.append(r), lo.append(-limit), hi.append(-margin)
        elif k == "V":
            rows.append(r), lo.append(margin), hi.append(limit)
        elif limit < np.pi:
            rows.append(r), lo.append(-limit), hi.append(limit)
    return AngleBounds(np.asarray(rows, dtype=np.int64), np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))


def held(system: System, bounds: AngleBounds, active: dict[int, float]) -> System:
    """``system`` with the fold angles of ``active`` (bound index -> value) held."""
    keys = sorted(active)
    opts = dataclasses.replace(
        system.options,
        angle_rows=bounds.rows[np.asarray(keys, dtype=np.int64)],
        angle_values=np.asarray([active[k] for k in keys], dtype=float),
    )
    return dataclasses.replace(system, options=opts)


def multipliers(system: System, x: NDArray, dx0: NDArray) -> NDArray[np.float64]:
    """``lam = (C C^T + eps I)^-1 (r + C dX0)`` (m,) at ``x`` (3 N_v,): the step is ``dX0 - C^T lam``."""
    r, J = system.evaluate(x, True)
    G = (J @ J.T).tocsc()
    eps = 1e-10 * max(float(G.diagonal().mean()), 1e-300)
    lu = spla.splu((G + eps * sp.identity(G.shape[0], format="csc")).tocsc())
    return lu.solve(r + J @ np.asarray(dx0, dtype=float).ravel())


def release(system: System, bounds: AngleBounds, active: dict[int, float], x: NDArray, dx0: NDArray) -> dict[int, float]:
    """The active bounds that still push against the drive ``dx0`` (3 N_v,) at ``x``."""
    if not active:
        return {}
    lam = multipliers(held(system, bounds, active), x, dx0)[-len(active):]
    keys = sorted(active)
    keep = {}
    for k, l in zip(keys, lam):
        lower = active[k] == bounds.lo[k]
        if (lower and l <= 0) or (not lower and l >= 0):
            keep[k] = active[k]
    return keep


def bounded_step(
    system: System,
    bounds: AngleBounds,
    x: NDArray,
    dx0: NDArray,
    active: dict[int, float],
    *,
    tol: float = TOL,
) -> tuple[NDArray[np.float64], float, int, dict[int, float]]:
    """:func:`fabkit.freeform.solve.step` that keeps ``bounds``: a step that breaks an
    inactive bound is redone with it held at the bound (added to ``active``).

    Returns the new point (3 N_v,), the share of ``dx0`` taken, Newton iterations and
    the active set after the step. Raises :class:`NotConverged` like ``step``.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    active = dict(active)
    quads = system.mesh.crease_quads
    for _ in range(len(bounds.rows) + 1):
        out, share, it = step(held(system, bounds, active), x, dx0, tol=tol)
        rho, _ = fold_angles(out.reshape(-1, 3), quads)
        bad = np.flatnonzero(bounds.violated(rho))
        bad = [int(k) for k in bad if int(k) not in active]
        if not bad:
            return out, share, it, active
        for k in bad:
            a = rho[bounds.rows[k]]
            active[k] = float(bounds.lo[k] if a < bounds.lo[k] else bounds.hi[k])
    raise NotConverged("the active set of fold-angle bounds did not settle")
