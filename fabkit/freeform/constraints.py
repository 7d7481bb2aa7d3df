"""Freeform constraints on the folded vertex positions X (3 N_v) and their sparse Jacobian.

Rows, in this order (Tachi, "Freeform Origami"):

* developability ``G_v = 2 pi - sum_k theta_k`` per interior vertex (radians);
* flat-foldability ``F_v = sum_k (-1)^k theta_k`` per interior vertex with an even
  number of creases, ``theta_k`` the sector between crease k and k + 1, a sum of
  triangle corners (radians);
* planarity of every facet hinge (split quad): the triple product of its
  diagonal and two apexes over the flat ``4 A_l A_r / |e|``: the sine of the
  hinge's fold angle (dimensionless);
* options: pinned vertices (3 rows each, length), a vertex on a plane (1 row),
  glued vertices (3 rows), mirror pairs about a plane (3 rows; 1 for a vertex on
  the mirror), edge lengths (1 row, length), fold angles held at a bound (1 row,
  radians; the active set of :mod:`fabkit.freeform.bounds`).

Angle gradients are Tachi's ``b_ij`` vectors: for the corner ``theta`` at ``j``
between ``u = x_i - x_j`` and ``w = x_k - x_j`` with unit normal ``n = u x w / |u x w|``,
``d theta / d x_i = -(n x u) / |u|^2`` (``-b_ij / l_ij``), ``d theta / d x_k =
(n x w) / |w|^2``, and ``d theta / d x_j`` minus their sum.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError, index_list
from fabkit.freeform.mesh import FreeformMesh


# ------------------------------------------------------------------ kernels
def corner_angles(X: NDArray, v: NDArray, a: NDArray, b: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Angles (C,) radians at ``v`` between ``a`` and ``b``, and their gradients (C, 3) in x_a, x_b.

    ``X`` (N, 3). The gradient in x_v is minus the sum of the two.
    """
    u = X[a] - X[v]
    w = X[b] - X[v]
    c = np.cross(u, w)
    s = np.linalg.norm(c, axis=1)
    angle = np.arctan2(s, np.einsum("ij,ij->i", u, w))
    n = c / np.where(s > 0, s, 1.0)[:, None]
    ga = -np.cross(n, u) / np.einsum("ij,ij->i", u, u)[:, None]
    gb = np.cross(n, w) / np.einsum("ij,ij->i", w, w)[:, None]
    return angle, ga, gb


def triple_products(X: NDArray, quads: NDArray) -> tuple[NDArray, NDArray]:
    """``det[x1 - x0, x2 - x0, x3 - x0]`` (P,) of quads (P, 4) and its gradient (P, 4, 3)."""
    x0 = X[quads[:, 0]]
    u, v, w = X[quads[:, 1]] - x0, X[quads[:, 2]] - x0, X[quads[:, 3]] - x0
    gu, gv, gw = np.cross(v, w), np.cross(w, u), np.cross(u, v)
    det = np.einsum("ij,ij->i", u, gu)
    grad = np.stack([-(gu + gv + gw), gu, gv, gw], axis=1)
    return det, grad


def fold_angles(X: NDArray, quads: NDArray) -> tuple[NDArray, NDArray]:
    """Fold angles (K,) radians, valley positive, of hinges (K, 4) [end0, end1, left, right]
    and their gradients (K, 4, 3).

    The angle is ``atan2(-(n_l x n_r) . e, n_l . n_r)`` (as :func:`fabkit.unfold.dihedral_angles`),
    ``n_l = e x (x_l - x0)``, ``n_r = (x_r - x0) x e``. Gradient in an apex: its face's unit
    normal over its height; in the ends: minus the apexes' gradients weighted by
    where their feet fall along the edge.
    """
    x0, x1, xl, xr = (X[quads[:, k]] for k in range(4))
    e = x1 - x0
    le2 = np.einsum("ij,ij->i", e, e)
    le = np.sqrt(le2)
    nl = np.cross(e, xl - x0)
    nr = np.cross(xr - x0, e)
    al, ar = np.einsum("ij,ij->i", nl, nl), np.einsum("ij,ij->i", nr, nr)
    sin = -np.einsum("ij,ij->i", np.cross(nl, nr), e) / le
    angle = np.arctan2(sin, np.einsum("ij,ij->i", nl, nr))
    gl = (le / al)[:, None] * nl
    gr = (le / ar)[:, None] * nr
    tl = (np.einsum("ij,ij->i", xl - x0, e) / le2)[:, None]
    tr = (np.einsum("ij,ij->i", xr - x0, e) / le2)[:, None]
    g0 = -(1 - tl) * gl - (1 - tr) * gr
    g1 = -tl * gl - tr * gr
    return angle, np.stack([g0, g1, gl, gr], axis=1)


def _coo_block(row0: int, rows: NDArray, verts: NDArray, grads: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Triplets for gradient blocks: ``rows`` (R,), ``verts`` (R, k), ``grads`` (R, k, 3)."""
    k = verts.shape[1]
    r = np.repeat(np.repeat(rows + row0, k), 3)
    c = (3 * verts[..., None] + np.arange(3)).reshape(-1)
    return r, c, grads.reshape(-1)


# -------------------------------------------------------------- the system
@dataclass(frozen=True)
class Options:
    """Optional constraints (all indices are vertex ids; positions in the pattern's units).

    Attributes:
        pins: (Np,) vertices held at ``pin_positions`` (Np, 3).
        plane_vertices: (Nq,) vertices kept on planes ``n . x = d``:
            ``plane_normals`` (Nq, 3) unit, ``plane_offsets`` (Nq,).
        glue: (Ng, 2) pairs of vertices made to coincide.
        mirror_normal, mirror_offset: the mirror plane ``n . x = d`` of ``mirror_pairs``
            (Nm, 2): ``x_a`` is the reflection of ``x_b`` (a == b: on the mirror).
        length_edges: (Nl,) edges of the triangulated sheet held at ``lengths`` (Nl,).
        angle_rows: (Na,) creases (rows of ``mesh.crease_quads``) whose fold angle is held
            at ``angle_values`` (Na,) radians: the active bounds of
            :mod:`fabkit.freeform.bounds` (M/V signs, fold-angle ranges).
    """

    pins: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pin_positions: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    plane_vertices: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    plane_normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    plane_offsets: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    glue: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    mirror_normal: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    mirror_offset: float = 0.0
    mirror_pairs: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    length_edges: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    lengths: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    angle_rows: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    angle_values: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


def make_options(
    n_vertices: int,
    *,
    pins: ArrayLike | None = None,
    pin_positions: ArrayLike | None = None,
    planes: list[tuple[int, ArrayLike, float]] | None = None,
    glue: ArrayLike | None = None,
    mirror: tuple[ArrayLike, float, ArrayLike] | None = None,
    length_edges: ArrayLike | None = None,
    lengths: ArrayLike | None = None,
) -> Options:
    """Checked :class:`Options`; raises InputError naming a bad index or shape."""

    def ids(values: ArrayLike | None, name: str, width: int | None = None) -> NDArray[np.int64]:
        a = np.zeros((0,) if width is None else (0, width), dtype=np.int64) if values is None else np.asarray(values)
        a = a.astype(np.int64).reshape((-1,) if width is None else (-1, width))
        bad = a[(a < 0) | (a >= n_vertices)]
        if len(bad):
            raise InputError(f"vertex {int(bad[0])} does not exist ({n_vertices} vertices)", where=name)
        return a

    p = ids(pins, "pins")
    pos = np.zeros((len(p), 3)) if pin_positions is None else np.asarray(pin_positions, dtype=float).reshape(-1, 3)
    if len(pos) != len(p):
        raise InputError(f"{len(pos)} positions for {len(p)} pinned vertices", where="pins")
    planes = planes or []
    pv = ids([q[0] for q in planes], "planes")
    pn = np.asarray([q[1] for q in planes], dtype=float).reshape(-1, 3)
    norms = np.linalg.norm(pn, axis=1)
    if (norms == 0).any():
        raise InputError(f"plane of vertex {int(pv[np.argmin(norms)])} has a zero normal", where="planes")
    pn = pn / np.where(norms > 0, norms, 1.0)[:, None]
    po = np.asarray([q[2] for q in planes], dtype=float)
    mn, mo, mp = np.array([1.0, 0.0, 0.0]), 0.0, np.zeros((0, 2), dtype=np.int64)
    if mirror is not None:
        mn = np.asarray(mirror[0], dtype=float)
        if np.linalg.norm(mn) == 0:
            raise InputError("the mirror plane has a zero normal", where="mirror")
        mn, mo, mp = mn / np.linalg.norm(mn), float(mirror[1]), ids(mirror[2], "mirror", 2)
    le = np.zeros(0, dtype=np.int64) if length_edges is None else np.asarray(length_edges, dtype=np.int64).ravel()
    ln = np.zeros(0) if lengths is None else np.asarray(lengths, dtype=float).ravel()
    if len(le) != len(ln):
        raise InputError(f"{len(ln)} lengths for {len(le)} edges", where="lengths")
    return Options(p, pos, pv, pn, po, ids(glue, "glue", 2), mn, mo, mp, le, ln)


@dataclass(frozen=True, eq=False)
class System:
    """The constraint system of a :class:`FreeformMesh`: residual and Jacobian of X.

    ``developable``, ``flat_foldable``, ``planar`` switch the three families.
    """

    mesh: FreeformMesh
    options: Options = field(default_factory=Options)
    developable: bool = True
    flat_foldable: bool = True
    planar: bool = True

    @property
    def num_variables(self) -> int:
        return 3 * self.mesh.num_vertices

    def counts(self) -> dict[str, int]:
        """Rows of each family."""
        m, o = self.mesh, self.options
        return {
            "developability": len(m.g_vertices) if self.developable else 0,
            "flat_foldability": len(m.f_vertices) if self.flat_foldable else 0,
            "planarity": len(m.hinge_edges) if self.planar else 0,
            "pins": 3 * len(o.pins),
            "planes": len(o.plane_vertices),
            "glue": 3 * len(o.glue),
            "mirror": sum(3 if a != b else 1 for a, b in o.mirror_pairs),
            "lengths": len(o.length_edges),
            "angles": len(o.angle_rows),
        }

    def families(self, r: NDArray) -> dict[str, float]:
        """Largest |residual| of each family in a residual vector (m,)."""
        out, start = {}, 0
        for name, n in self.counts().items():
            if n:
                out[name] = float(np.abs(r[start : start + n]).max())
            start += n
        return out

    def evaluate(self, x: NDArray, jacobian: bool = True) -> tuple[NDArray[np.float64], sp.csr_matrix | None]:
        """Residual (m,) and Jacobian (m, 3 N_v) at ``x`` (3 N_v,) or (N_v, 3)."""
        m, o = self.mesh, self.options
        X = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        n = self.num_variables
        res: list[NDArray] = []
        trip: list[tuple[NDArray, NDArray, NDArray]] = []
        row0 = 0
        need_angles = self.developable or self.flat_foldable
        if need_angles:
            theta, ga, gb = corner_angles(X, m.corner_vertex, m.corner_next, m.corner_prev)
            verts = np.column_stack([m.corner_vertex, m.corner_next, m.corner_prev])
            grads = np.stack([-(ga + gb), ga, gb], axis=1)
        if self.developable:
            use = m.corner_g_row >= 0
            ng = len(m.g_vertices)
            res.append(2 * np.pi - np.bincount(m.corner_g_row[use], weights=theta[use], minlength=ng))
            if jacobian:
                trip.append(_coo_block(row0, m.corner_g_row[use], verts[use], -grads[use]))
            row0 += ng
        if self.flat_foldable:
            use = m.corner_f_row >= 0
            nf = len(m.f_vertices)
            s = m.corner_sign[use]
            res.append(np.bincount(m.corner_f_row[use], weights=s * theta[use], minlength=nf))
            if jacobian:
                trip.append(_coo_block(row0, m.corner_f_row[use], verts[use], s[:, None, None] * grads[use]))
            row0 += nf
        if self.planar:
            det, g = triple_products(X, m.hinge_quads)
            res.append(det / m.hinge_scale)
            if jacobian:
                rows = np.arange(len(det))
                trip.append(_coo_block(row0, rows, m.hinge_quads, g / m.hinge_scale[:, None, None]))
            row0 += len(det)
        if len(o.pins):
            res.append((X[o.pins] - o.pin_positions).ravel())
            if jacobian:
                k = len(o.pins)
                rows = row0 + np.arange(3 * k)
                trip.append((rows, (3 * o.pins[:, None] + np.arange(3)).ravel(), np.ones(3 * k)))
            row0 += 3 * len(o.pins)
        if len(o.plane_vertices):
            pv = o.plane_vertices
            res.append(np.einsum("ij,ij->i", X[pv], o.plane_normals) - o.plane_offsets)
            if jacobian:
                trip.append(_coo_block(row0, np.arange(len(pv)), pv[:, None], o.plane_normals[:, None, :]))
            row0 += len(pv)
        if len(o.glue):
            a, b = o.glue[:, 0], o.glue[:, 1]
            res.append((X[a] - X[b]).ravel())
            if jacobian:
                k = len(a)
                rows = row0 + np.arange(3 * k)
                ca = (3 * a[:, None] + np.arange(3)).ravel()
                cb = (3 * b[:, None] + np.arange(3)).ravel()
                trip.append((np.concatenate([rows, rows]), np.concatenate([ca, cb]), np.r_[np.ones(3 * k), -np.ones(3 * k)]))
            row0 += 3 * len(o.glue)
        if len(o.mirror_pairs):
            nrm, d = o.mirror_normal, o.mirror_offset
            reflect = np.eye(3) - 2 * np.outer(nrm, nrm)
            for a, b in o.mirror_pairs:  # a handful of rows: a loop is fine
                if a == b:
                    res.append(np.array([X[a] @ nrm - d]))
                    if jacobian:
                        trip.append((np.full(3, row0), 3 * a + np.arange(3), nrm.copy()))
                    row0 += 1
                    continue
                res.append(X[a] - (reflect @ X[b] + 2 * d * nrm))
                if jacobian:
                    rows = row0 + np.repeat(np.arange(3), 3)
                    cols_b = np.tile(3 * b + np.arange(3), 3)
                    trip.append((row0 + np.arange(3), 3 * a + np.arange(3), np.ones(3)))
                    trip.append((rows, cols_b, -reflect.ravel()))
                row0 += 3
        if len(o.length_edges):
            ev = m.triangulated.edges_vertices[o.length_edges]
            d = X[ev[:, 1]] - X[ev[:, 0]]
            ln = np.linalg.norm(d, axis=1)
            res.append(ln - o.lengths)
            if jacobian:
                u = d / ln[:, None]
                trip.append(_coo_block(row0, np.arange(len(ln)), ev, np.stack([-u, u], axis=1)))
            row0 += len(ln)
        if len(o.angle_rows):
            quads = m.crease_quads[o.angle_rows]
            rho, g = fold_angles(X, quads)
            res.append(rho - o.angle_values)
            if jacobian:
                trip.append(_coo_block(row0, np.arange(len(rho)), quads, g))
            row0 += len(rho)
        r = np.concatenate(res) if res else np.zeros(0)
        if not jacobian:
            return r, None
        if trip:
            rows, cols, vals = (np.concatenate(t) for t in zip(*trip))
        else:
            rows = cols = np.zeros(0, dtype=np.int64)
            vals = np.zeros(0)
        J = sp.csr_matrix((vals, (rows, cols)), shape=(len(r), n))
        return r, J

    def residual(self, x: NDArray) -> NDArray[np.float64]:
        """Residual (m,) at ``x``."""
        return self.evaluate(x, False)[0]


def check_vertices(ids: ArrayLike, n_vertices: int, where: str) -> NDArray[np.int64]:
    """Vertex ids (k,), refused with InputError when out of range."""
    a = np.asarray(ids, dtype=np.int64).ravel()
    bad = a[(a < 0) | (a >= n_vertices)]
    if len(bad):
        raise InputError(f"vertices {index_list(bad)} do not exist ({n_vertices} vertices)", where=where)
    return a
