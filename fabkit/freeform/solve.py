"""Steps on the constraint manifold (Tachi, "Freeform Origami").

A step moves the folded vertices X (3 N_v) by ``dX = dX0 + y``: ``dX0`` is what a
driver asks for (drag, attraction to a surface, folding), ``y`` the minimum-norm
solution of ``C y = -r - C dX0``, i.e. ``dX = -C^+ r + (I - C^+ C) dX0``. Newton
corrections ``X <- X - C^+ r`` then bring X back onto ``r = 0``. ``C^+`` is applied
through one sparse LU of ``C C^T + eps I`` per iteration
(:class:`fabkit.rigid.solve.GramSolver`; C is rank-deficient at the flat state and
its rows are redundant on quad meshes, see DESIGN.md's numerics note).

Steps are capped (the largest vertex move of ``dX0``), rolled back and halved when
the corrector fails or moves a vertex by more than the step itself asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from fabkit.errors import FabkitError
from fabkit.freeform.constraints import System
from fabkit.rigid.solve import GramSolver

if TYPE_CHECKING:  # bounds imports this module
    from fabkit.freeform.bounds import AngleBounds

Driver = Callable[[NDArray[np.float64]], NDArray[np.float64]]
"""``driver(X) -> dX0``: positions (N_v, 3) to the displacement (N_v, 3) it asks for."""

MAX_GN_MOVE = 0.05
"""Largest vertex move of one Gauss-Newton step of :func:`closest_isometric`, a share of the size."""

MAX_MOVE = 0.1
"""Default cap of a step's drive: the largest vertex move as a share of the mean edge
length (a share of the sheet's size took 43 halvings in 20 steps of a 16 x 16 design)."""

POLISH_EPS = 1e-12
"""Regularisation of :func:`polish`, relative to the mean diagonal of ``C C^T``."""

MAX_ANGLE_STEP = 0.25
"""Largest change of any fold angle in one accepted step, radians (larger: halved)."""

STALL = 4
"""Newton iterations without a 10% gain after which :func:`project` gives up."""

TOL = 1e-12
"""Max-norm of the residual a step must reach (radians; sines; lengths / sheet size)."""


class NotConverged(FabkitError):
    """Newton's corrections did not reach the constraint manifold."""


def project(
    system: System, x: NDArray, tol: float = TOL, max_iter: int = 60
) -> tuple[NDArray[np.float64], int, float]:
    """Newton with minimum-norm steps from ``x`` (3 N_v,) to ``r(x) = 0``.

    Returns the point, the iterations used and the final max-norm residual; raises
    :class:`NotConverged` when the residual stops shrinking or grows non-finite.
    Pin, glue and length rows are lengths: they are scaled by the sheet's size.
    """
    x = np.array(x, dtype=np.float64).ravel()
    best = np.inf
    stall = 0
    for it in range(max_iter + 1):
        r, J = system.evaluate(x, True)
        err = _error(system, r)
        if err <= tol:
            return x, it, err
        if not np.isfinite(err) or it == max_iter:
            break
        # the regularised solve converges linearly in directions with sigma^2 near eps:
        # only a residual that stops shrinking for STALL iterations is a failure
        stall = stall + 1 if err > 0.9 * best else 0
        if stall >= STALL:
            break
        best = min(best, err)
        x = x - GramSolver(J).min_norm(r)
    raise NotConverged(f"the constraints did not converge (residual {err:.3g} after {it} Newton iterations)")


def sharp_min_norm(J: sp.csr_matrix, r: NDArray, eps_relative: float = POLISH_EPS) -> NDArray[np.float64]:
    """``J^T (J J^T + eps I)^-1 r`` (n,) with a small ``eps`` (``eps_relative`` of the mean
    diagonal): one sparse LU, symmetric mode (the matrix is positive definite)."""
    G = (J @ J.T).tocsc()
    if G.shape[0] == 0:
        return np.zeros(J.shape[1])
    eps = eps_relative * max(float(G.diagonal().mean()), 1e-300)
    lu = spla.splu(
        (G + eps * sp.identity(G.shape[0], format="csc")).tocsc(),
        permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True},
    )
    return J.T @ lu.solve(r)


def polish(system: System, x: NDArray, iterations: int = 4) -> NDArray[np.float64]:
    """Up to ``iterations`` more Newton steps from ``x`` (3 N_v,) on the manifold,
    regularised 100 times less than a step's (:data:`POLISH_EPS`), keeping the best point.

    Residuals at 1e-12 are fine for a step, but a developed pattern inherits them as
    an error of its intrinsic geometry that folding amplifies (the tan-linear family of
    a flat-foldable quad mesh multiplies it by the scale factor; a 16 x 16 design left
    at 4e-13 closed the rigid loops only to 3e-11): the final state is taken down to
    rounding (~1e-14) before it is developed. Only near a folded state, where
    ``C C^T`` is far from singular but for redundant rows.
    """
    x = np.array(x, dtype=np.float64).ravel()
    r, J = system.evaluate(x, True)
    best, best_err = x, _error(system, r)
    for _ in range(iterations):
        if best_err < 1e-15:
            break
        x = x - sharp_min_norm(J, r)
        r, J = system.evaluate(x, True)
        err = _error(system, r)
        if not np.isfinite(err):
            break
        if err < best_err:
            best, best_err = x, err
    return best


def _error(system: System, r: NDArray) -> float:
    """Max-norm of a residual, length rows relative to the sheet's size."""
    if len(r) == 0:
        return 0.0
    c = system.counts()
    angles = c["developability"] + c["flat_foldability"] + c["planarity"]
    held = len(r) - c["angles"]  # fold angles at their bounds: radians, last
    head = float(np.abs(r[:angles]).max(initial=0.0))
    tail = float(np.abs(r[angles:held]).max(initial=0.0)) / system.mesh.size
    bound = float(np.abs(r[held:]).max(initial=0.0))
    return max(head, tail, bound)


def max_residuals(system: System, x: NDArray) -> dict[str, float]:
    """Largest |G|, |F|, planarity and option residuals at ``x``."""
    return system.families(system.residual(x))


def tangent(system: System, x: NDArray, dx0: NDArray) -> NDArray[np.float64]:
    """``dX0 + y`` (3 N_v,) with ``y`` the least-norm solution of ``C y = -r - C dX0``."""
    r, J = system.evaluate(x, True)
    solver = GramSolver(J)
    dx0 = np.asarray(dx0, dtype=np.float64).ravel()
    return dx0 - solver.min_norm(r + J @ dx0)


def _angle_jump(system: System, x: NDArray, y: NDArray) -> float:
    """Largest change of a fold angle from ``x`` to ``y`` (3 N_v,), radians; a facet hinge
    that is not near 0 (planarity's triple product also vanishes at +-180 deg) counts
    as a jump of pi."""
    from fabkit.freeform.constraints import fold_angles

    mesh = system.mesh
    X, Y = np.asarray(x).reshape(-1, 3), np.asarray(y).reshape(-1, 3)
    jump = 0.0
    if len(mesh.crease_quads):
        a0, _ = fold_angles(X, mesh.crease_quads)
        a1, _ = fold_angles(Y, mesh.crease_quads)
        jump = float(np.abs(np.angle(np.exp(1j * (a1 - a0)))).max())
    if system.planar and len(mesh.hinge_quads):
        h, _ = fold_angles(Y, mesh.hinge_quads)
        if (np.abs(h) > 0.5 * np.pi).any():
            jump = np.pi
    return jump


@dataclass
class StepLog:
    """What a run of :func:`run` did: per accepted step the largest residual, the
    vertex move, the driver's energy (if any); rejected (halved) steps."""

    residuals: list[float] = field(default_factory=list)
    moves: list[float] = field(default_factory=list)
    energies: list[float] = field(default_factory=list)
    rejected: int = 0
    newton_iterations: int = 0
    degenerate: int = -1
    """The triangle whose area stopped the run (``run(..., min_area=)``), -1 if none."""
    held: list[int] = field(default_factory=list)
    """Fold-angle bounds held after each step (runs with bounds only)."""
    stopped: str = ""
    """Why the run ended before its last step ("" if it did not): no step held the constraints."""


def step(
    system: System, x: NDArray, dx0: NDArray, *, tol: float = TOL, halvings: int = 8
) -> tuple[NDArray[np.float64], float, int]:
    """One constrained step from ``x`` (3 N_v,) toward ``x + dx0``, halved until it holds.

    Returns the new point, the share of ``dx0`` taken (1, 1/2, ...) and the Newton
    iterations. Raises :class:`NotConverged` if even the smallest step fails.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    dx0 = np.asarray(dx0, dtype=np.float64).ravel()
    asked = float(np.abs(dx0).max(initial=0.0))
    share = 1.0
    last: Exception | None = None
    for _ in range(halvings + 1):
        try:
            trial = x + tangent(system, x, share * dx0)
            out, it, _ = project(system, trial, tol)
            moved = float(np.linalg.norm((out - x).reshape(-1, 3), axis=1).max(initial=0.0))
            jump = _angle_jump(system, x, out)
            if moved > 4.0 * np.sqrt(3) * share * asked + 1e-9 * system.mesh.size:
                last = NotConverged(f"the corrector moved a vertex by {moved:.3g} for a step of {share * asked:.3g}")
            elif jump > MAX_ANGLE_STEP:
                last = NotConverged(f"a fold angle jumped by {np.degrees(jump):.3g} deg in one step")
            else:
                return out, share, it
        except NotConverged as err:
            last = err
        share *= 0.5
    raise NotConverged(f"no step holds the constraints: {last}")


def run(
    system: System,
    x: NDArray,
    driver: Driver,
    *,
    steps: int = 20,
    max_move: float = MAX_MOVE,
    tol: float = TOL,
    energy: Callable[[NDArray], float] | None = None,
    progress: Callable[[int, NDArray], None] | None = None,
    stop: float = 1e-9,
    bounds: AngleBounds | None = None,
    min_area: float | None = None,
) -> tuple[NDArray[np.float64], StepLog]:
    """Drive ``x`` (N_v, 3) by ``driver`` for up to ``steps`` constrained steps.

    Each step asks for ``driver(X)``, capped so that no vertex moves more than
    ``max_move`` times the mesh's mean edge length, and keeps the constraints to ``tol``.
    Stops early when the projected drive is below ``stop`` times the size (a
    driver at rest), or when no step holds (``log.stopped`` says why; the state is
    the last accepted one). ``progress(k, X)`` after every accepted step.
    ``bounds`` (:class:`fabkit.freeform.bounds.AngleBounds`): fold-angle inequalities
    kept by an active set (:func:`fabkit.freeform.bounds.bounded_step`); the start
    must satisfy them. ``log.held`` counts the bounds held after each step.
    ``min_area``: stop after a step that leaves a triangle's folded area below
    ``min_area`` times the squared mean edge length (``log.degenerate`` names it;
    :mod:`fabkit.freeform.collapse` can collapse it).
    Returns the final positions (N_v, 3) and a :class:`StepLog`.
    """
    from fabkit.freeform import bounds as bnd

    size = system.mesh.size
    active: dict[int, float] = {}
    current = system
    X = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    log = StepLog()
    x_flat, _, _ = project(system, X.ravel(), tol)
    for k in range(steps):
        X = x_flat.reshape(-1, 3)
        dx0 = np.asarray(driver(X), dtype=np.float64).reshape(-1, 3)
        moving = np.linalg.norm(dx0, axis=1).max(initial=0.0)
        cap = max_move * system.mesh.edge_scale
        if moving > cap:
            dx0 = dx0 * (cap / moving)
        if bounds is not None:
            active = bnd.release(system, bounds, active, x_flat, dx0.ravel())
            current = bnd.held(system, bounds, active)
        free = tangent(current, x_flat, dx0.ravel()) if moving > 0 else np.zeros_like(x_flat)
        if np.linalg.norm(free.reshape(-1, 3), axis=1).max(initial=0.0) < stop * size:
            break
        try:
            if bounds is None:
                new, share, it = step(system, x_flat, dx0, tol=tol)
            else:
                new, share, it, active = bnd.bounded_step(system, bounds, x_flat, dx0, active, tol=tol)
                current = bnd.held(system, bounds, active)
                log.held.append(len(active))
        except NotConverged as err:  # a singular configuration ahead: keep the last good state
            log.stopped = f"stopped after {k} of {steps} steps: {err}"
            break
        log.rejected += int(round(-np.log2(share)))
        log.newton_iterations += it
        log.moves.append(float(np.linalg.norm((new - x_flat).reshape(-1, 3), axis=1).max()))
        x_flat = new
        log.residuals.append(float(np.abs(current.residual(x_flat)).max(initial=0.0)))
        if energy is not None:
            log.energies.append(float(energy(x_flat.reshape(-1, 3))))
        if progress is not None:
            progress(k + 1, x_flat.reshape(-1, 3))
        if min_area is not None:
            from fabkit.freeform.collapse import folded_areas

            tris = system.mesh.triangles
            areas = folded_areas(x_flat.reshape(-1, 3), tris)
            t = int(np.argmin(areas))
            scale = system.mesh.edge_scale**2
            if areas[t] < min_area * scale:
                log.degenerate = t
                log.stopped = (
                    f"stopped after {k + 1} of {steps} steps: triangle {t} (vertices "
                    f"{', '.join(str(int(v)) for v in tris[t])}) is degenerate, folded area "
                    f"{areas[t]:.3g} ({areas[t] / scale:.2g} of the mean edge length squared)"
                )
                break
    return x_flat.reshape(-1, 3), log


# ------------------------------------------------------------------- drivers
def drag_driver(vertices: NDArray, points: NDArray) -> Driver:
    """Pull ``vertices`` (k,) toward ``points`` (k, 3): ``dX0 = p - x`` on them, 0 elsewhere."""
    vertices = np.asarray(vertices, dtype=np.int64)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)

    def drive(X: NDArray) -> NDArray:
        d = np.zeros_like(X)
        np.add.at(d, vertices, points - X[vertices])
        return d

    return drive


def fold_driver(system: System, amount: float = 1.0) -> Driver:
    """Fold (``amount`` > 0) or unfold (< 0) every crease uniformly toward its target:
    ``dX0 = amount sum_e sign(target_e) grad rho_e`` (target 0: toward 0)."""
    from fabkit.freeform.constraints import fold_angles

    mesh = system.mesh
    quads = mesh.crease_quads
    target = mesh.triangulated.edges_foldAngle[mesh.crease_edges]

    def drive(X: NDArray) -> NDArray:
        rho, g = fold_angles(X, quads)
        w = np.where(target != 0, np.sign(target), -np.sign(rho)) * amount
        if amount < 0:
            w = np.where(np.abs(rho) > 1e-9, -np.sign(rho) * abs(amount), 0.0)
        d = np.zeros_like(X)
        np.add.at(d, quads.ravel(), (w[:, None, None] * g).reshape(-1, 3))
        return d

    return drive


def sum_drivers(*drivers: Driver) -> Driver:
    """The sum of several drivers."""
    return lambda X: sum(d(X) for d in drivers)


def rigidity_nullity(system: System, x: NDArray, tol: float = 1e-9) -> int:
    """Nullity of the rigid-panel Jacobian at ``x`` (N_v, 3): rows are the lengths of
    every edge of the triangulated sheet and the planarity of every facet hinge.

    A one-DOF rigid-foldable quad mesh in a generic folded state has 7: six rigid
    motions and its folding. Dense SVD (small meshes).
    """
    mesh = system.mesh
    lengths = System(
        mesh,
        options=_length_options(mesh, x),
        developable=False,
        flat_foldable=False,
        planar=True,
    )
    _, J = lengths.evaluate(np.asarray(x).ravel(), True)
    A = J.toarray()
    # planarity rows are sines (1/length); lengths are lengths: scale both to O(1)
    c = lengths.counts()
    A[: c["planarity"]] *= mesh.size
    s = np.linalg.svd(A, compute_uv=False)
    return int(A.shape[1] - (s > tol * s[0]).sum())


def _length_options(mesh, x):
    from fabkit.freeform.constraints import make_options

    X = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    ev = mesh.triangulated.edges_vertices
    return make_options(
        mesh.num_vertices,
        length_edges=np.arange(len(ev)),
        lengths=np.linalg.norm(X[ev[:, 1]] - X[ev[:, 0]], axis=1),
    )


# -------------------------------------------------------- closest intrinsic
def closest_isometric(
    system: System,
    x: NDArray,
    lengths: NDArray,
    *,
    tol: float = 1e-13,
    max_iter: int = 30,
    weight: float = 1e-6,
) -> tuple[NDArray[np.float64], int]:
    """The point of ``r = 0`` nearest ``x`` in edge lengths: Gauss-Newton on
    ``min |l(X) - lengths|^2 + mu |X - x|^2`` (every edge of the triangulated sheet)
    subject to the constraints, each iteration one sparse LU of the KKT matrix
    ``[[L^T L + mu I, C^T], [C, -delta I]]``. ``mu`` (``weight`` times the mean
    diagonal of ``L^T L``) anchors what lengths do not see, rigid motions and the
    folding itself (without it the fold drifts to the flat-folded state);
    ``delta`` absorbs redundant constraint rows. Ends with Newton to ``tol``.

    ``x`` (N_v, 3) or (3 N_v,), ``lengths`` (E_tri,). Returns the point (3 N_v,) and
    the Gauss-Newton iterations.
    """
    mesh = system.mesh
    ev = mesh.triangulated.edges_vertices
    x = np.array(x, dtype=np.float64).ravel()
    anchor = x.copy()
    n = len(x)
    size = mesh.size
    it = 0
    for it in range(1, max_iter + 1):
        r, C = system.evaluate(x, True)
        X = x.reshape(-1, 3)
        d = X[ev[:, 1]] - X[ev[:, 0]]
        ln = np.linalg.norm(d, axis=1)
        u = d / ln[:, None]
        rows = np.repeat(np.arange(len(ev)), 6)
        cols = (3 * ev[:, [0, 0, 0, 1, 1, 1]] + np.array([0, 1, 2, 0, 1, 2])).ravel()
        L = sp.csr_matrix((np.hstack([-u, u]).ravel(), (rows, cols)), shape=(len(ev), n))
        H = (L.T @ L).tocsr()
        mu = weight * float(H.diagonal().mean())
        cc = (C @ C.T).diagonal()
        delta = 1e-14 * float(cc.mean()) if len(cc) else 0.0
        m = C.shape[0]
        K = sp.bmat(
            [[H + mu * sp.identity(n), C.T], [C, -delta * sp.identity(m)]], format="csc"
        )
        rhs = np.concatenate([-(L.T @ (ln - lengths)) - mu * (x - anchor), -r])
        sol = spla.splu(K).solve(rhs)
        dx = sol[:n]
        longest = float(np.linalg.norm(dx.reshape(-1, 3), axis=1).max(initial=0.0))
        if longest > MAX_GN_MOVE * size:  # far from the manifold: a shorter, safer step
            dx *= MAX_GN_MOVE * size / longest
        x = x + dx
        if longest < 1e-10 * size and _error(system, r) < 1e-9:
            break
    x, _, _ = project(system, x, tol)
    return x, it
