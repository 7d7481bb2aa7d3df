"""Origamizer layout (Tachi 2010): tuck angles theta and widths w by two linear steps.

Notation of the lecture. Around vertex i the ring alternates face corners (angle
alpha) and gaps: an interior edge e = (a, b), a < b, carries theta_e = theta(a, b)
= -theta(b, a) and w_e = w(a, b), with w(b, a) = w_e + 2 l_e sin(theta_e / 2); a
boundary vertex has one outside gap o with theta(i, o), w(i, o).

1. sum of theta over the ring = 2 pi - sum of alpha (C_theta x = b, one row per
   vertex; C depends only on connectivity, C C^T factored once).
2. closure of the vertex-tucking molecule: sum_n w(i, g_n) (cos Phi_n, sin Phi_n) = 0,
   Phi_n = Theta_1 + ... + Theta_n, Theta = theta(prev gap)/2 + alpha + theta(next gap)/2
   (C_w y = d, two rows per vertex, linear once theta is fixed).

Each step takes the minimum-norm solution C^+ b; the inequalities (|theta| < pi,
convex paper theta(i, o) >= pi, 0 <= Theta < pi, w >= 0 at both ends of a tuck) are
imposed inside the solution space by a linear program (HiGHS, scipy.optimize.linprog):
theta nearest the minimum-norm one in L1, w of least tuck area after a widest-margin
phase; the result is projected back onto C x = b to machine precision.

Then the widths are refined so that every vertex-tucking molecule gets a valid
(flat-foldable) Voronoi crease layout: the Gabriel condition of its tuck sides,
quadratic in w, by a sequential LP inside the closure's solution space (see
``gabriel_refine``); the tuck angles stay fixed (not enforced: the lecture's phi
conditions on theta, edge splitting).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import linprog
from scipy.sparse.linalg import splu

from fabkit.errors import InputError
from fabkit.origamizer.mesh import HalfEdges, Surface

THETA_MARGIN = np.radians(0.5)
"""Margin (radians) of the strict angle inequalities |theta| < pi and Theta < pi."""
GABRIEL_MARGIN = 1e-3
"""Margin of the molecules' Gabriel condition (c_k - c_j).(c_{k+1} - c_j) >= margin |c_{k+1} - c_k|^2."""
SQP_RINGS = 2
"""Rings of unknowns around the violated molecules that the Gabriel refinement moves."""
AREA_WEIGHT = 1e-3
"""Price of tuck area against Gabriel violation in the refinement (both per unit length squared)."""


@dataclass(frozen=True)
class Rings:
    """Vertex rings as CSR slot arrays (S,): slot k is a face corner followed by a gap.

    ``corner`` half-edge (origin = the vertex), ``alpha`` its angle (rad), ``gap_edge``
    the interior edge after it (-1 for the outside gap), ``gap_sign`` +1 if the vertex
    is the edge's first end, ``gap_var`` the unknown's index (edges first, then one
    outside unknown per boundary vertex).
    """

    offsets: NDArray[np.int64]
    vertex: NDArray[np.int64]
    corner: NDArray[np.int64]
    alpha: NDArray[np.float64]
    gap_edge: NDArray[np.int64]
    gap_sign: NDArray[np.float64]
    gap_var: NDArray[np.int64]
    interior_edges: NDArray[np.int64]  # ids (into he.edges) of the interior edges, in variable order
    edge_var: NDArray[np.int64]  # (E,) variable of each edge, -1 on boundary edges
    boundary_vertices: NDArray[np.int64]  # in outside-variable order
    lengths: NDArray[np.float64]  # (E,) edge lengths

    @property
    def num_vars(self) -> int:
        return len(self.interior_edges) + len(self.boundary_vertices)

    @property
    def num_vertices(self) -> int:
        return len(self.offsets) - 1


def corner_angles(surface: Surface, he: HalfEdges) -> NDArray[np.float64]:
    """Face angle (H,) at the origin of every half-edge, radians."""
    x = surface.vertices
    a = x[he.target] - x[he.origin]
    b = x[he.origin[he.prev]] - x[he.origin]
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.arctan2(cross, np.einsum("ij,ij->i", a, b))


def build_rings(surface: Surface, he: HalfEdges) -> Rings:
    """The ring of every vertex, CCW seen from the front, starting after the outside gap."""
    n_v = surface.num_vertices
    alpha_h = corner_angles(surface, he)
    n_e = len(he.edges)
    interior = np.bincount(he.edge, minlength=n_e) == 2
    interior_edges = np.flatnonzero(interior)
    edge_var = np.full(n_e, -1, dtype=np.int64)
    edge_var[interior_edges] = np.arange(len(interior_edges))
    start = np.full(n_v, -1, dtype=np.int64)
    start[he.origin] = np.arange(len(he.origin))
    bnd = he.twin < 0
    start[he.origin[bnd]] = np.flatnonzero(bnd)
    is_bnd = np.zeros(n_v, dtype=bool)
    is_bnd[he.origin[bnd]] = True
    boundary_vertices = np.flatnonzero(is_bnd)
    out_var = np.full(n_v, -1, dtype=np.int64)
    out_var[boundary_vertices] = len(interior_edges) + np.arange(len(boundary_vertices))
    corners: list[int] = []
    offsets = [0]
    for v in range(n_v):
        h0 = int(start[v])
        h = h0
        while True:
            corners.append(h)
            t = int(he.twin[he.prev[h]])
            if t < 0 or t == h0:
                break
            h = t
        offsets.append(len(corners))
    corner = np.asarray(corners, dtype=np.int64)
    off = np.asarray(offsets, dtype=np.int64)
    vertex = np.repeat(np.arange(n_v), np.diff(off))
    gap_he = he.prev[corner]  # incoming half-edge of the corner: the edge to the next face
    gap_edge = np.where(he.twin[gap_he] >= 0, he.edge[gap_he], -1)
    gap_sign = np.where(gap_edge >= 0, np.where(he.edges[np.maximum(gap_edge, 0), 0] == vertex, 1.0, -1.0), 1.0)
    gap_var = np.where(gap_edge >= 0, edge_var[np.maximum(gap_edge, 0)], out_var[vertex])
    lengths = np.linalg.norm(surface.vertices[he.edges[:, 1]] - surface.vertices[he.edges[:, 0]], axis=1)
    return Rings(off, vertex, corner, alpha_h[corner], gap_edge, gap_sign, gap_var, interior_edges,
                 edge_var, boundary_vertices, lengths)


def _prev_slot(rings: Rings) -> NDArray[np.int64]:
    """Index of the previous slot in the same ring (cyclic), (S,)."""
    k = np.arange(len(rings.vertex))
    first = rings.offsets[rings.vertex]
    size = rings.offsets[rings.vertex + 1] - first
    return first + (k - first - 1) % size


def theta_matrix(rings: Rings) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
    """C_theta (V, n) and b = 2 pi - sum alpha (V,)."""
    n_v = rings.num_vertices
    C = sp.csr_matrix((rings.gap_sign, (rings.vertex, rings.gap_var)), shape=(n_v, rings.num_vars))
    b = 2 * np.pi - np.bincount(rings.vertex, weights=rings.alpha, minlength=n_v)
    return C, b


class NormalSolver:
    """Minimum-norm solutions and projections for C x = b: C C^T + eps I factored once (sparse LU)."""

    def __init__(self, C: sp.spmatrix, eps: float = 0.0) -> None:
        self.C = sp.csr_matrix(C)
        M = (self.C @ self.C.T).tocsc()
        if eps:
            M = M + eps * sp.identity(M.shape[0], format="csc")
        self.lu = splu(M)

    def min_norm(self, b: NDArray) -> NDArray:
        return self.C.T @ self.lu.solve(np.asarray(b, dtype=np.float64))

    def project(self, x: NDArray, b: NDArray, iterations: int = 3) -> NDArray:
        """x moved least (in L2) onto C x = b, refined ``iterations`` times."""
        for _ in range(iterations):
            x = x - self.C.T @ self.lu.solve(self.C @ x - b)
        return x


def _theta_of_slot(rings: Rings, x: NDArray) -> NDArray:
    return rings.gap_sign * x[rings.gap_var]


def turning_angles(rings: Rings, x: NDArray) -> NDArray[np.float64]:
    """Theta of each slot's corner (S,): half the gap before + alpha + half the gap after."""
    t = _theta_of_slot(rings, x)
    return 0.5 * t[_prev_slot(rings)] + rings.alpha + 0.5 * t


def _turning_rows(rings: Rings) -> tuple[sp.csr_matrix, NDArray]:
    """Theta = T x + alpha as a sparse matrix T (S, n)."""
    s = np.arange(len(rings.vertex))
    p = _prev_slot(rings)
    rows = np.concatenate([s, s])
    cols = np.concatenate([rings.gap_var[p], rings.gap_var])
    vals = np.concatenate([0.5 * rings.gap_sign[p], 0.5 * rings.gap_sign])
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(s), rings.num_vars)), rings.alpha


def _constrained_slots(rings: Rings) -> NDArray[np.bool_]:
    """Slots whose Theta must lie in [0, pi): all at interior vertices, at boundary vertices of >= 3 faces."""
    size = np.diff(rings.offsets)[rings.vertex]
    boundary = np.zeros(rings.num_vertices, dtype=bool)
    boundary[rings.boundary_vertices] = True
    return ~boundary[rings.vertex] | (size >= 3)


@dataclass(frozen=True)
class Layout:
    """Solved tuck parameters.

    ``theta`` (n,) and ``w`` (n,) per unknown (interior edges, then outside gaps),
    ``w_far`` (E_int,) = w(b, a) of every interior edge; residuals of the two linear
    systems (max abs), which inequalities were imposed (``held``) and the worst value of each.
    """

    rings: Rings
    theta: NDArray[np.float64]
    w: NDArray[np.float64]
    w_far: NDArray[np.float64]
    theta_residual: float
    w_residual: float
    held: tuple[str, ...]
    inequalities: dict = field(default_factory=dict)

    def w_of_slot(self) -> NDArray[np.float64]:
        """w(i, gap) of every slot (S,)."""
        r = self.rings
        out = self.w[r.gap_var].copy()
        far = (r.gap_edge >= 0) & (r.gap_sign < 0)
        out[far] = self.w_far[r.gap_var[far]]
        return out

    def theta_of_slot(self) -> NDArray[np.float64]:
        return _theta_of_slot(self.rings, self.theta)


def solve_theta(rings: Rings, *, convex_paper: bool = True, turning_cap: float = np.pi) -> tuple[NDArray, float, tuple[str, ...]]:
    """theta (n,) meeting sum theta = 2 pi - sum alpha, and the inequalities that could be held."""
    C, b = theta_matrix(rings)
    solver = NormalSolver(C)
    x0 = solver.min_norm(b)
    n_int = len(rings.interior_edges)
    n = rings.num_vars
    T_all, alpha_all = _turning_rows(rings)
    use = _constrained_slots(rings)
    T, alpha = T_all[use], alpha_all[use]
    inner = use & ~_outside_adjacent_slots(rings)
    T_in, alpha_in = T_all[inner], alpha_all[inner]
    lim = np.pi - THETA_MARGIN
    F = _forced_zero_rows(rings)
    levels = [("convex_paper", "theta_range", "Theta_range"), ("theta_range", "Theta_range"),
              ("theta_range", "Theta_range_inner"), ("theta_range",)]
    if not convex_paper:
        levels = levels[1:]
    for held in levels:
        lo = np.full(n, -np.inf)
        hi = np.full(n, np.inf)
        lo[:n_int], hi[:n_int] = -lim, lim
        if "convex_paper" in held:
            lo[n_int:] = np.pi
        rows, rhs = [], []
        if "Theta_range" in held:
            rows += [T, -T]
            rhs += [min(lim, turning_cap) - alpha, alpha]
        if "Theta_range_inner" in held:
            rows += [T_in, -T_in]
            rhs += [min(lim, turning_cap) - alpha_in, alpha_in]
        rows.append(F)
        rhs.append(np.zeros(F.shape[0]))
        if _feasible(x0, lo, hi, rows, rhs):
            return solver.project(x0, b), float(np.abs(C @ x0 - b).max(initial=0.0)), held
        # L1-nearest feasible point: x = x0 + p - m, p, m >= 0
        eye = sp.identity(n, format="csr")
        A_eq = sp.hstack([C, -C]).tocsr()
        b_eq = b - C @ x0
        A_ub_parts = [sp.hstack([eye, -eye]), sp.hstack([-eye, eye])]
        b_ub_parts = [np.where(np.isfinite(hi), hi - x0, 1e30), np.where(np.isfinite(lo), x0 - lo, 1e30)]
        for R, r in zip(rows, rhs):
            A_ub_parts.append(sp.hstack([R, -R]))
            b_ub_parts.append(r - R @ x0)
        res = linprog(np.ones(2 * n), A_ub=sp.vstack(A_ub_parts).tocsr(), b_ub=np.concatenate(b_ub_parts),
                      A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
        if res.status == 0:
            x = x0 + res.x[:n] - res.x[n:]
            x = solver.project(x, b)
            return x, float(np.abs(C @ x - b).max(initial=0.0)), held
    x = solver.project(x0, b)
    return x, float(np.abs(C @ x - b).max(initial=0.0)), ()


def _outside_adjacent_slots(rings: Rings) -> NDArray[np.bool_]:
    """Slots whose corner touches the outside gap (a corner of the paper's boundary)."""
    out = rings.gap_edge < 0
    return out | out[_prev_slot(rings)]


def _forced_zero_rows(rings: Rings) -> sp.csr_matrix:
    """Rows -theta(i, e) <= 0 at boundary vertices of two faces (one interior edge e).

    Such a vertex's molecule is a 2-gon whose closure forces w(i, e) = 0 unless its two
    face angles are equal, so the tuck must widen away from it: theta(i, e) >= 0.
    """
    size = np.diff(rings.offsets)[rings.vertex]
    boundary = np.zeros(rings.num_vertices, dtype=bool)
    boundary[rings.boundary_vertices] = True
    nxt = rings.offsets[rings.vertex] + (np.arange(len(rings.vertex)) - rings.offsets[rings.vertex] + 1) % size
    unequal = np.abs(rings.alpha - rings.alpha[nxt]) > 1e-12
    slots = np.flatnonzero(boundary[rings.vertex] & (size == 2) & (rings.gap_edge >= 0) & unequal)
    return sp.csr_matrix((-rings.gap_sign[slots], (np.arange(len(slots)), rings.gap_var[slots])),
                         shape=(len(slots), rings.num_vars))


def _forced_point_vertices(rings: Rings) -> NDArray[np.int64]:
    """Boundary vertices whose molecule closure forces every width to 0 (1 face, or 2 unequal angles)."""
    size = np.diff(rings.offsets)
    v = rings.boundary_vertices
    first = rings.offsets[v]
    two = size[v] == 2
    unequal = np.zeros(len(v), dtype=bool)
    unequal[two] = np.abs(rings.alpha[first[two]] - rings.alpha[first[two] + 1]) > 1e-12
    return v[(size[v] == 1) | unequal]


def _feasible(x, lo, hi, rows, rhs, tol: float = 1e-12) -> bool:
    if (x < lo - tol).any() or (x > hi + tol).any():
        return False
    return all((R @ x <= r + tol).all() for R, r in zip(rows, rhs))


def closure_system(rings: Rings, theta: NDArray) -> tuple[sp.csr_matrix, NDArray, NDArray]:
    """C_w (2V, n), d (2V,) and the side directions Phi (S,) of the closure given theta."""
    Theta = turning_angles(rings, theta)
    # Phi of slot k = sum of Theta of the corners after the first gap up to slot k's gap
    first = rings.offsets[rings.vertex]
    csum = np.cumsum(Theta)
    base = np.concatenate([[0.0], csum])[first]
    # gap of slot k follows corner k; corner k+1 turns by Theta[k+1]; Phi_k = sum_{m=first+1}^{k} Theta_m
    phi = csum - base - Theta[first]
    rows = np.concatenate([2 * rings.vertex, 2 * rings.vertex + 1])
    cols = np.concatenate([rings.gap_var, rings.gap_var])
    vals = np.concatenate([np.cos(phi), np.sin(phi)])
    A = sp.csr_matrix((vals, (rows, cols)), shape=(2 * rings.num_vertices, rings.num_vars))
    far = (rings.gap_edge >= 0) & (rings.gap_sign < 0)
    extra = np.zeros(len(rings.vertex))
    e = rings.gap_edge[far]
    extra[far] = 2 * rings.lengths[e] * np.sin(0.5 * theta[rings.gap_var[far]])
    d = -np.concatenate([
        np.bincount(rings.vertex, weights=extra * np.cos(phi), minlength=rings.num_vertices),
        np.bincount(rings.vertex, weights=extra * np.sin(phi), minlength=rings.num_vertices),
    ])
    d = np.column_stack([d[: rings.num_vertices], d[rings.num_vertices:]]).ravel()
    return A, d, phi


def solve_w(rings: Rings, theta: NDArray, *, margin: float = 0.05, blends: tuple[float, ...] = (1.0,),
            judge=None, refine: bool = True) -> tuple[NDArray, NDArray, float, dict]:
    """Widths w (n,) and w(b, a) (E_int,): closure, both ends >= 0, least tuck area.

    Phase 1 maximises sum of t_k, t_k = min(width of tuck end k, ``margin`` x mean edge
    length) over the tuck ends at interior vertices (ends the closure forces to 0 stay
    0); phase 2 minimises the tuck area sum l cos(theta/2) (w + w_far)/2 keeping every
    end >= t_k / 2. Of the blends ``share`` x least-area + (1 - share) x widest, the
    first with ``judge(w, w_far) == 0`` (else the smallest) is kept.
    Returns (w, w_far, closure residual, info).
    """
    A, d, _ = closure_system(rings, theta)
    n_int = len(rings.interior_edges)
    n = rings.num_vars
    ell = rings.lengths[rings.interior_edges]
    delta = 2 * ell * np.sin(0.5 * theta[:n_int])  # w_far = w + delta
    boundary = np.zeros(rings.num_vertices, dtype=bool)
    boundary[rings.boundary_vertices] = True
    edges = _edge_ends(rings)
    rows_a = np.flatnonzero(~boundary[edges[:, 0]])
    rows_b = np.flatnonzero(~boundary[edges[:, 1]])
    k_a, k_b = len(rows_a), len(rows_b)
    k = k_a + k_b
    scale = margin * float(rings.lengths.mean())
    slack = 1e-9 * float(rings.lengths.mean())
    lo = np.concatenate([np.maximum(0.0, -delta), np.zeros(n - n_int)]) - slack
    hi = np.full(n, np.inf)
    # molecules that closure forces to a point (one face, or a 2-gon of unequal angles):
    # their widths are fixed at 0 and their (degenerate) closure rows dropped
    forced = _forced_point_vertices(rings)
    keep = np.ones(2 * rings.num_vertices, dtype=bool)
    keep[2 * forced] = keep[2 * forced + 1] = False
    for slot in np.flatnonzero(np.isin(rings.vertex, forced)):
        var = rings.gap_var[slot]
        if rings.gap_edge[slot] < 0 or rings.gap_sign[slot] > 0:
            lo[var] = hi[var] = 0.0
        else:
            lo[var] = hi[var] = -delta[var]
    A, d = A[keep], d[keep]
    # G w <= h - t: the end widths as -w_e (a end), -w_e - delta (b end)
    G = sp.vstack([
        sp.csr_matrix((np.full(k_a, -1.0), (np.arange(k_a), rows_a)), shape=(k_a, n)),
        sp.csr_matrix((np.full(k_b, -1.0), (np.arange(k_b), rows_b)), shape=(k_b, n)),
    ]).tocsr()
    h = np.concatenate([np.zeros(k_a), delta[rows_b]])
    A_eq = sp.hstack([A, sp.csr_matrix((A.shape[0], k))]).tocsr()
    c = np.concatenate([np.zeros(n), -np.ones(k)])
    bounds = list(zip(lo, np.where(np.isfinite(hi), hi, None))) + [(0.0, scale)] * k
    res = linprog(c, A_ub=sp.hstack([G, sp.identity(k, format="csr")]).tocsr() if k else None,
                  b_ub=h if k else None, A_eq=A_eq, b_eq=d, bounds=bounds, method="highs")
    if res.status != 0:
        raise InputError(
            "no tuck widths w >= 0 close every vertex-tucking molecule for these tuck angles "
            f"({res.message.strip()}); edge splitting is not implemented: refine the mesh",
        )
    t = res.x[n:]
    info: dict = {"zero_width_ends": int((t < 1e-9 * scale).sum()), "tuck_ends": int(k)}
    weight = np.concatenate([ell * np.cos(0.5 * theta[:n_int]), np.full(n - n_int, 0.5 * float(ell.mean()))])
    res2 = linprog(weight, A_ub=G if k else None, b_ub=(h - 0.5 * t) if k else None,
                   A_eq=A, b_eq=d, bounds=list(zip(lo, np.where(np.isfinite(hi), hi, None))), method="highs")
    wide = res.x[:n]
    least = res2.x if res2.status == 0 else wide
    fixed = np.isfinite(hi)
    A_free = A[:, ~fixed].tocsr()
    d_free = d - A[:, fixed] @ hi[fixed]
    solver = NormalSolver(A_free, eps=1e-12 * float((A_free.multiply(A_free)).sum() / max(A.shape[0], 1)))
    A_all, d_all, _ = closure_system(rings, theta)
    best = None
    # blends of the least-area and the widest solutions (both feasible, so every blend is):
    # keep the one whose vertex-tucking molecules have the fewest invalid crease layouts
    for share in blends:
        y = share * least + (1 - share) * wide
        y[fixed] = hi[fixed]
        y[~fixed] = solver.project(y[~fixed], d_free, iterations=5)
        bad = 0 if judge is None else judge(y, y[:n_int] + delta)
        if best is None or bad < best[0]:
            best = (bad, share, y)
        if bad == 0:
            break
    bad, share, y = best
    info["least_area_share"] = share
    info["gabriel_violations"], info["sqp_iterations"] = 0, 0
    if bad and refine:
        lo_r, hi_r = lo + slack, hi.copy()  # the true bounds: the LP's own tolerance stays within the slack
        lo_r[fixed] = hi_r[fixed] = hi[fixed]
        z, ginfo = gabriel_refine(rings, theta, y.copy(), A, lo_r, hi_r)
        z[~fixed] = solver.project(z[~fixed], d_free, iterations=5)
        bad_z = judge(z, z[:n_int] + delta)
        info.update(ginfo)
        if bad_z < bad:
            y, bad = z, bad_z
    info["invalid_molecules"] = int(bad)
    residual = float(np.abs(A_all @ y - d_all).max(initial=0.0))
    return y, y[:n_int] + delta, residual, info



def _molecule_corners(rings: Rings, phi: NDArray, delta: NDArray) -> tuple[sp.csr_matrix, sp.csr_matrix, NDArray, NDArray]:
    """Corner copies of every vertex-tucking molecule as affine maps of the unknowns y (n,).

    Rebuilt from the sides alone (as ``crease_pattern.invalid_molecules``): corner j of
    vertex v's ring (global index = slot offsets[v] + j) sits at
    sum_{m < j} w(v, gap m) (cos Phi_m, sin Phi_m), with w(v, gap) = y[var] (+ delta[var]
    at an edge's second end). Returns Bx, By (S, n) and ex, ey (S,): c = (Bx y + ex, By y + ey).
    """
    S = len(rings.vertex)
    n = rings.num_vars
    far = (rings.gap_edge >= 0) & (rings.gap_sign < 0)
    off = np.where(far, delta[np.where(far, rings.gap_var, 0)], 0.0)
    rows, cols, vx, vy = [], [], [], []
    ex = np.zeros(S)
    ey = np.zeros(S)
    cx, cy = np.cos(phi), np.sin(phi)
    for v in range(rings.num_vertices):
        a, b = int(rings.offsets[v]), int(rings.offsets[v + 1])
        for j in range(a + 1, b):
            m = np.arange(a, j)
            rows.append(np.full(len(m), j))
            cols.append(rings.gap_var[m])
            vx.append(cx[m])
            vy.append(cy[m])
            ex[j] = float(off[m] @ cx[m])
            ey[j] = float(off[m] @ cy[m])
    r = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    Bx = sp.csr_matrix((np.concatenate(vx) if vx else np.zeros(0), (r, c)), shape=(S, n))
    By = sp.csr_matrix((np.concatenate(vy) if vy else np.zeros(0), (r, c)), shape=(S, n))
    return Bx, By, ex, ey


def _gabriel_triples(rings: Rings) -> NDArray[np.int64]:
    """(Q, 3) global corner indices (k, k + 1, j): tuck side k of a molecule of >= 3 corners, every other corner j."""
    out = []
    for v in range(rings.num_vertices):
        a, b = int(rings.offsets[v]), int(rings.offsets[v + 1])
        N = b - a
        if N < 3:
            continue
        for k in range(N):
            k1 = (k + 1) % N
            if rings.gap_edge[a + k] < 0:
                continue  # the paper's boundary: ridges may cross it anywhere
            for j in range(N):
                if j != k and j != k1:
                    out.append((a + k, a + k1, a + j))
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def gabriel_refine(rings: Rings, theta: NDArray, y: NDArray, A: sp.csr_matrix, lo: NDArray, hi: NDArray,
                   iterations: int = 40) -> tuple[NDArray, dict]:
    """Widths y (n,) moved within A y = const and lo <= y <= hi so that every molecule is Gabriel.

    The Voronoi crease layout of a convex vertex-tucking molecule is valid (every Voronoi
    vertex inside, every ridge leaving its side's midpoint inward) exactly when no corner
    lies in the closed disk on a side as diameter: g = (c_k - c_j) . (c_{k+1} - c_j) > 0 for
    every side k and other corner j (then each point of side k is nearer its own ends than
    any other corner, so the Voronoi diagram crosses the polygon only at the midpoints).
    g is quadratic in y; a sequential LP (HiGHS) with a trust region minimises the summed
    violation (below ``GABRIEL_MARGIN`` x the side's squared length), keeping the closure
    rows A and the bounds. Returns the widths and {'gabriel_violations', 'sqp_iterations'}.
    """
    n_int = len(rings.interior_edges)
    ell = rings.lengths[rings.interior_edges]
    delta = 2 * ell * np.sin(0.5 * theta[:n_int])
    delta = np.concatenate([delta, np.zeros(rings.num_vars - n_int)])
    _, _, phi = closure_system(rings, theta)
    Bx, By, ex, ey = _molecule_corners(rings, phi, delta)
    tri = _gabriel_triples(rings)
    L = float(rings.lengths.mean())
    info = {"gabriel_violations": 0, "sqp_iterations": 0}
    if not len(tri):
        return y, info
    k, k1, j = tri.T
    cx, cy = Bx @ y + ex, By @ y + ey
    apart = np.minimum(np.hypot(cx[k] - cx[j], cy[k] - cy[j]), np.hypot(cx[k1] - cx[j], cy[k1] - cy[j]))
    k, k1, j = tri[apart > 1e-7 * L].T  # a corner on a side's end (a zero-width tuck end) is one corner
    Dk, Dk1 = (Bx[k] - Bx[j]).tocsr(), (Bx[k1] - Bx[j]).tocsr()
    Ek, Ek1 = (By[k] - By[j]).tocsr(), (By[k1] - By[j]).tocsr()
    Sx, Sy = (Bx[k1] - Bx[k]).tocsr(), (By[k1] - By[k]).tocsr()
    fixed = lo >= hi
    free = np.flatnonzero(~fixed)

    def parts(y):
        ax, ay = Dk @ y + ex[k] - ex[j], Ek @ y + ey[k] - ey[j]
        bx, by = Dk1 @ y + ex[k1] - ex[j], Ek1 @ y + ey[k1] - ey[j]
        sx, sy = Sx @ y + ex[k1] - ex[k], Sy @ y + ey[k1] - ey[k]
        return ax, ay, bx, by, sx, sy

    def violation(y):
        ax, ay, bx, by, sx, sy = parts(y)
        g = ax * bx + ay * by - GABRIEL_MARGIN * (sx * sx + sy * sy)
        return g

    def merit(y):
        return float(np.maximum(0.0, -violation(y)).sum())

    # tuck area per unit width (as solve_w's phase 2): a small price on widening
    area = np.concatenate([ell * np.cos(0.5 * theta[:n_int]), np.full(rings.num_vars - n_int, 0.5 * float(ell.mean()))])
    rho = 0.2 * L
    cur = merit(y)
    tv = rings.vertex[k]  # the molecule of every triple
    is_free = np.zeros(rings.num_vars, dtype=bool)
    is_free[free] = True
    it = 0
    for it in range(1, iterations + 1):
        if cur <= 1e-14 * L * L:
            break
        ax, ay, bx, by, sx, sy = parts(y)
        g = ax * bx + ay * by - GABRIEL_MARGIN * (sx * sx + sy * sy)
        # only the widths within SQP_RINGS rings of the violated molecules move, and only the
        # molecules those widths touch are linearised
        near_v = np.unique(tv[g < 0])
        for _ in range(SQP_RINGS):
            near_v = np.unique(rings.vertex[np.isin(rings.gap_var, rings.gap_var[np.isin(rings.vertex, near_v)])])
        cols = np.unique(rings.gap_var[np.isin(rings.vertex, near_v)])
        cols = cols[is_free[cols]]
        touched = np.unique(rings.vertex[np.isin(rings.gap_var, cols)])
        J = (sp.diags(bx) @ Dk + sp.diags(by) @ Ek + sp.diags(ax) @ Dk1 + sp.diags(ay) @ Ek1
             - 2 * GABRIEL_MARGIN * (sp.diags(sx) @ Sx + sp.diags(sy) @ Sy)).tocsr()[:, cols]
        near = np.flatnonzero(np.isin(tv, touched) & (g < 4 * rho * np.abs(J).sum(axis=1).A1 + 1e-12 * L * L))
        q = len(near)
        nf = len(cols)
        A_loc = A[:, cols].tocsr()
        A_loc = A_loc[np.flatnonzero(np.diff(A_loc.indptr))]
        # variables: dy (nf), s (q) >= 0;  -J dy - s <= g;  A dy = 0
        c = np.concatenate([AREA_WEIGHT * area[cols], np.full(q, 1.0)]) / (L * L)
        A_ub = sp.hstack([-J[near], -sp.identity(q, format="csr")]).tocsr()
        A_eq = sp.hstack([A_loc, sp.csr_matrix((A_loc.shape[0], q))]).tocsr()
        lo_d = np.maximum(lo[cols] - y[cols], -rho)
        hi_d = np.minimum(hi[cols] - y[cols], rho)
        bounds = np.column_stack([np.concatenate([np.minimum(lo_d, 0.0), np.zeros(q)]),
                                  np.concatenate([np.maximum(hi_d, 0.0), np.full(q, np.inf)])])
        res = linprog(c, A_ub=A_ub, b_ub=g[near], A_eq=A_eq, b_eq=np.zeros(A_loc.shape[0]), bounds=bounds,
                      method="highs-ipm")  # interior point: 3-4x faster than simplex here
        if res.status != 0:
            break
        trial = y.copy()
        trial[cols] += res.x[:nf]
        new = merit(trial)
        lin = float(res.x[nf:].sum()) + float(np.maximum(0.0, -g[np.setdiff1d(np.arange(len(g)), near)]).sum())
        if lin >= 0.99 * cur:
            if new < cur:
                y, cur = trial, new
            break  # a stationary point of the violation: these tuck angles allow no better
        if new < cur:
            y, cur = trial, new
            rho = min(2 * rho, L)
        else:
            rho *= 0.3
            if rho < 1e-6 * L:
                break
    info["sqp_iterations"] = it
    info["gabriel_violations"] = int((violation(y) < -1e-12 * L * L).sum())
    return y, info


def _edge_ends(rings: Rings) -> NDArray[np.int64]:
    """(E_int, 2) vertices (a, b) of each interior edge variable."""
    out = np.zeros((len(rings.interior_edges), 2), dtype=np.int64)
    slots = np.flatnonzero(rings.gap_edge >= 0)
    v = rings.gap_var[slots]
    first = rings.gap_sign[slots] > 0
    out[v[first], 0] = rings.vertex[slots[first]]
    out[v[~first], 1] = rings.vertex[slots[~first]]
    return out


def layout(surface: Surface, *, convex_paper: bool = True, margin: float = 0.05) -> Layout:
    """Solve theta then w for a disk surface (see the module docstring)."""
    he = surface.halfedges()
    rings = build_rings(surface, he)
    if len(rings.boundary_vertices) == 0:
        raise InputError("a closed surface has no outside gap: theta cannot close (open it with a cut)")
    theta, theta_res, held = solve_theta(rings, convex_paper=convex_paper)
    from fabkit.origamizer.crease_pattern import invalid_molecules

    def judge(w: NDArray, w_far: NDArray) -> int:
        return invalid_molecules(rings, theta, Layout(rings, theta, w, w_far, 0.0, 0.0, ()).w_of_slot())

    w, w_far, w_res, info = solve_w(rings, theta, margin=margin, blends=(1.0, 0.5, 0.25, 0.0), judge=judge)
    ineq = inequality_report(rings, theta, w, w_far)
    return Layout(rings, theta, w, w_far, theta_res, w_res, held, {**ineq, **info})


def inequality_report(rings: Rings, theta: NDArray, w: NDArray, w_far: NDArray) -> dict:
    """Worst values of the lecture's inequalities (radians, lengths)."""
    n_int = len(rings.interior_edges)
    Theta = turning_angles(rings, theta)
    use = _constrained_slots(rings)
    return {
        "max_abs_theta": float(np.abs(theta[:n_int]).max(initial=0.0)),
        "min_theta_outside": float(theta[n_int:].min(initial=np.inf)),
        "Theta_min": float(Theta[use].min(initial=np.inf)),
        "Theta_max": float(Theta[use].max(initial=0.0)),
        "min_w": float(min(w.min(initial=np.inf), w_far.min(initial=np.inf))),
    }
