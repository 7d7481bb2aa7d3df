"""The rigid-origami linkage of a crease pattern: fold-angle variables and closure loops.

A rigid folded state is given by the fold angle of every hinge (Tachi, "Simulation
of Rigid Origami", Origami4 2009; belcastro and Hull 2002). Walking around a closed
loop of faces, the rigid transforms of the hinges crossed compose to the identity.
The loops used here generate every loop of faces:

* one *vertex loop* per interior vertex: the faces around it in counter-clockwise
  order. Each crossing is a rotation by the hinge's fold angle about the hinge's
  direction out of the vertex; the rotations compose to the identity
  (3 equations per vertex);
* one *hole loop* per hole (all boundary cycles but one): the ring of faces along the
  hole's boundary; crossings are rotations about hinge *lines*, composed as 4x4
  rigid transforms (6 equations per hole).

**Conventions.** Fold angles are radians, valley positive. Crossing hinge ``e``
counter-clockwise around vertex ``v`` from face ``R`` to face ``L`` (``L`` on the
left of the direction ``d`` from ``v`` along ``e``) gives ``T_L = T_R o Rot(d, rho_e)``
in flat coordinates, for either orientation of ``e``: the loops need no signs.

**Seams (tubes).** A tube is not a planar sheet. It is given as a crease pattern
(one or more flat pieces) whose boundary edges are glued in pairs by the metadata key
``fabkit:seams``::

    {"edges": [[a0, b0], [a1, b1], ...],        # boundary edges glued pairwise
     "foldAngle": [deg, ...],                    # optional targets, FOLD degrees
     "assignment": "MV.."}                       # optional, one letter per seam

Edge ``b`` is placed onto edge ``a`` by the proper plane isometry that puts its face
on the other side of ``a``; the glued pair is one hinge with one fold angle, reported
on both edges. Crossing a seam adds that isometry (a *gauge*) to the loop, so glued
vertices need not be developable (a tube made of two sheets). A glued vertex whose
faces close up gets a vertex loop; the boundary cycles of the glued surface give the
hole loops (a tube has two rims: one loop condition).

Only orientable glued surfaces of genus 0 (disks with holes) are supported; anything
else raises :class:`fabkit.errors.InvalidPattern` naming the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping
import weakref

import numpy as np
from numpy.typing import NDArray
import scipy.sparse as sp

from fabkit.errors import InvalidPattern, index_list
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern

SEAM_KEY = "fabkit:seams"
START_KEY = "fabkit:start_foldAngle"
"""Metadata key of a rest state (E,) in FOLD degrees that motions start from (default flat)."""

FREE_ASSIGNMENTS = "FJ"
"""Facet edges: free hinges by default, fixed flat with ``rigid_facets=True``."""

SOURCE_KEY = "fabkit:sheet_source"
"""Metadata of one sheet cut out of a larger pattern (:mod:`fabkit.rigid.sheets`): a
mapping of ``vertices``, ``edges`` and ``faces`` to int arrays, the source pattern's
index of each of the sheet's own, so that messages name the indices the user knows."""


def source_ids(cp: CreasePattern, kind: str, ids: NDArray | list[int]) -> NDArray[np.int64]:
    """Indices (k,) in the source pattern of ``cp``'s ``kind`` (vertices/edges/faces) ``ids``."""
    ids = np.asarray(ids, dtype=np.int64)
    spec = cp.metadata.get(SOURCE_KEY)
    return ids if spec is None else np.asarray(spec[kind], dtype=np.int64)[ids]


def source_id(cp: CreasePattern, kind: str, index: int) -> int:
    """One index in the source pattern (see :func:`source_ids`)."""
    return int(source_ids(cp, kind, [index])[0])


# --------------------------------------------------------------------- rotations
def rotations(axes: NDArray, angles: NDArray) -> NDArray[np.float64]:
    """Rotation matrices (N, 3, 3) about unit ``axes`` (N, 3) by ``angles`` (N,) radians."""
    c, s = np.cos(angles), np.sin(angles)
    t = 1.0 - c
    x, y, z = axes[:, 0], axes[:, 1], axes[:, 2]
    tx, ty, tz = t * x, t * y, t * z
    sx, sy, sz = s * x, s * y, s * z
    txy, txz, tyz = tx * y, tx * z, ty * z
    return np.stack(
        [c + tx * x, txy - sz, txz + sy, txy + sz, c + ty * y, tyz - sx, txz - sy, tyz + sx, c + tz * z], axis=1
    ).reshape(-1, 3, 3)


def rotation_log(matrices: NDArray) -> NDArray[np.float64]:
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3); accurate near the identity."""
    w = 0.5 * np.stack(
        [
            matrices[:, 2, 1] - matrices[:, 1, 2],
            matrices[:, 0, 2] - matrices[:, 2, 0],
            matrices[:, 1, 0] - matrices[:, 0, 1],
        ],
        axis=1,
    )
    sin = np.linalg.norm(w, axis=1)
    cos = 0.5 * (np.trace(matrices, axis1=1, axis2=2) - 1.0)
    angle = np.arctan2(sin, cos)
    scale = np.where(sin > 1e-300, angle / np.where(sin > 1e-300, sin, 1.0), 1.0)
    out = w * scale[:, None]
    # near pi the antisymmetric part vanishes: take the axis from the symmetric part
    near_pi = (cos < 0) & (sin < 1e-6)
    if near_pi.any():
        for i in np.flatnonzero(near_pi):
            b = 0.5 * (matrices[i] + np.eye(3))
            k = int(np.argmax(np.diag(b)))
            axis = b[:, k] / np.sqrt(max(b[k, k], 1e-300))
            out[i] = angle[i] * axis / np.linalg.norm(axis)
    return out


def _compose(w, x, y, z, bw, bv) -> NDArray[np.float64]:
    """Hamilton products (4, k) of quaternions (w, x, y, z) (k,) each and (bw (k,), bv (3, k))."""
    bx, by, bz = bv
    return np.stack(
        [
            w * bw - x * bx - y * by - z * bz,
            w * bx + x * bw + y * bz - z * by,
            w * by - x * bz + y * bw + z * bx,
            w * bz + x * by - y * bx + z * bw,
        ]
    )


def _rotate(w, x, y, z, v: NDArray) -> NDArray[np.float64]:
    """Vectors v (3, k) rotated by unit quaternions (w, x, y, z) (k,) each: (3, k)."""
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.stack([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)])


def _quaternion_log(q: NDArray) -> NDArray[np.float64]:
    """Rotation vectors (k, 3) of unit quaternions q (4, k), angles in [0, pi]."""
    sign = np.where(q[0] < 0.0, -1.0, 1.0)  # q and -q are one rotation
    w, v = q[0] * sign, q[1:] * sign
    norm = np.sqrt((v * v).sum(axis=0))
    angle = 2.0 * np.arctan2(norm, w)
    scale = np.where(norm > 1e-300, angle / np.where(norm > 1e-300, norm, 1.0), 2.0)
    return (v * scale).T


def _quaternion_matrices(q: NDArray) -> NDArray[np.float64]:
    """Rotation matrices (k, 3, 3) of unit quaternions q (4, k)."""
    w, x, y, z = q
    return np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        axis=1,
    ).reshape(-1, 3, 3)


# ------------------------------------------------------------------- the linkage
@dataclass(frozen=True, eq=False)
class Linkage:
    """Fold-angle variables and closure loops of a crease pattern (read-only arrays).

    Attributes:
        crease_pattern: the sheet.
        rigid_facets: whether ``F``/``J`` edges are fixed flat (not variables).
        variable_edges: (n,) crease-pattern edge of each variable.
        variable_partners: (n,) the glued partner edge of a seam variable, else -1.
        seam_targets: (n,) target radians of seam variables (nan: none), nan elsewhere.
        loop_offsets: (L+1,) CSR offsets of the vertex loops into the crossing arrays.
        loop_vertices: (L,) a crease-pattern vertex of each vertex loop (for messages).
        loop_closing: (L, 3, 3) constant rotation closing each loop (identity unless
            the loop crosses seams at a non-developable glued vertex).
        crossing_variables: (N,) variable crossed at each position of a vertex loop.
        crossing_axes: (N, 3) unit hinge direction out of the vertex, unrolled flat frame.
        holes: hole loops, each a dict of ``variables`` (k,), ``axes`` (k, 3),
            ``points`` (k, 3) and ``closing`` (4, 4).
        length_scale: characteristic length (sheet diameter) scaling translations.
    """

    crease_pattern: CreasePattern
    rigid_facets: bool
    variable_edges: NDArray[np.int64]
    variable_partners: NDArray[np.int64]
    seam_targets: NDArray[np.float64]
    loop_offsets: NDArray[np.int64]
    loop_vertices: NDArray[np.int64]
    loop_closing: NDArray[np.float64]
    crossing_variables: NDArray[np.int64]
    crossing_axes: NDArray[np.float64]
    holes: tuple[Mapping[str, NDArray], ...]
    length_scale: float

    @property
    def num_variables(self) -> int:
        return len(self.variable_edges)

    @property
    def num_loops(self) -> int:
        return len(self.loop_vertices)

    @property
    def num_constraints(self) -> int:
        """Rows of the constraint Jacobian: 3 per vertex loop, 6 per hole loop."""
        return 3 * self.num_loops + 6 * len(self.holes)

    # ----------------------------------------------------- angle conversions
    def to_variables(self, edge_angles: NDArray) -> NDArray[np.float64]:
        """Variable values (n,) from fold angles of every edge (E,), radians."""
        return np.asarray(edge_angles, dtype=np.float64)[self.variable_edges].copy()

    def to_edges(self, values: NDArray) -> NDArray[np.float64]:
        """Fold angles of every edge (E,) from variable values (n,); fixed edges 0."""
        out = np.zeros(self.crease_pattern.num_edges)
        out[self.variable_edges] = values
        seam = self.variable_partners >= 0
        out[self.variable_partners[seam]] = values[seam]
        return out

    def row_vertex(self, row: int) -> int | None:
        """Crease-pattern vertex of a constraint row (None for a hole loop row)."""
        loop = row // 3
        return int(self.loop_vertices[loop]) if loop < self.num_loops else None

    # ----------------------------------------------------------- evaluation
    @property
    def _plan(self) -> "_Plan":
        return _plan_of(self)

    def residual(self, values: NDArray) -> NDArray[np.float64]:
        """Closure residual (m,): rotation vectors of the vertex loops, then per hole
        the rotation vector and translation / ``length_scale`` of the loop transform."""
        return self.evaluate(values, jacobian=False)[0]

    def evaluate(self, values: NDArray, jacobian: bool = True) -> tuple[NDArray[np.float64], sp.csr_matrix | None]:
        """Residual (m,) and, if asked, the sparse Jacobian (m, n) at ``values`` (n,).

        The Jacobian is the left-trivialised derivative of the loop products: the
        column of a crossing is the hinge direction carried into the loop's base
        frame (for hole loops the hinge line's Pluecker coordinates, moment scaled by
        ``1 / length_scale``). At a closed state the base frame of a vertex loop is a
        face's frame, so the columns are the folded hinge directions.
        """
        plan = self._plan
        values = np.asarray(values, dtype=np.float64)
        n_loops = self.num_loops
        # unit quaternions (w, x, y, z) of every crossing, position-major (position k of
        # every loop that long), composed per loop; rotations act on the hinge directions
        half = 0.5 * values[plan.sorted_variables]
        sin = np.sin(half)
        rot_w = np.cos(half)
        q = np.empty((4, n_loops))
        bounds = plan.bounds
        if plan.planar:
            # every hinge direction lies in its flat frame (z = 0): the products below are the
            # general ones (_compose, _rotate) with the terms of that zero left out
            ax, ay = plan.sorted_axes_t[0], plan.sorted_axes_t[1]
            rot_x, rot_y = ax * sin, ay * sin
            cols_t = np.empty((3, len(half))) if jacobian else None
            if len(bounds) > 1:
                a, b = bounds[0], bounds[1]
                q[0, : b - a], q[1, : b - a], q[2, : b - a], q[3, : b - a] = rot_w[a:b], rot_x[a:b], rot_y[a:b], 0.0
                if jacobian:
                    cols_t[0, a:b], cols_t[1, a:b], cols_t[2, a:b] = ax[a:b], ay[a:b], 0.0
            for k in range(1, len(bounds) - 1):
                a, b = bounds[k], bounds[k + 1]
                m = b - a
                w, x, y, z = q[0, :m], q[1, :m], q[2, :m], q[3, :m]
                bw, bx, by = rot_w[a:b], rot_x[a:b], rot_y[a:b]
                if jacobian:
                    vx, vy = ax[a:b], ay[a:b]
                    tx, ty, tz = -2.0 * (z * vy), 2.0 * (z * vx), 2.0 * (x * vy - y * vx)
                    cols_t[0, a:b] = vx + w * tx + (y * tz - z * ty)
                    cols_t[1, a:b] = vy + w * ty + (z * tx - x * tz)
                    cols_t[2, a:b] = w * tz + (x * ty - y * tx)
                q[0, :m], q[1, :m], q[2, :m], q[3, :m] = (
                    w * bw - x * bx - y * by,
                    w * bx + x * bw - z * by,
                    w * by + y * bw + z * bx,
                    x * by - y * bx + z * bw,
                )
            crossing_data = cols_t.ravel() if jacobian else None  # by component: see _Plan.permutation_t
        else:
            rot_v = plan.sorted_axes_t * sin  # (3, N)
            cols = np.empty((len(half), 3)) if jacobian else None
            if len(bounds) > 1:
                a, b = bounds[0], bounds[1]
                q[0, : b - a], q[1:, : b - a] = rot_w[a:b], rot_v[:, a:b]  # identity times the first rotation
                if jacobian:
                    cols[a:b] = plan.sorted_axes[a:b]
            for k in range(1, len(bounds) - 1):
                a, b = bounds[k], bounds[k + 1]
                w, x, y, z = q[:, : b - a]
                if jacobian:
                    cols[a:b] = _rotate(w, x, y, z, plan.sorted_axes_t[:, a:b]).T
                q[:, : b - a] = _compose(w, x, y, z, rot_w[a:b], rot_v[:, a:b])
            crossing_data = cols.ravel() if jacobian else None
        q = q[:, plan.inverse_order]  # back to loop order
        if plan.closing_identity:
            closed_log = _quaternion_log(q)
        else:
            closed_log = rotation_log(_quaternion_matrices(q) @ self.loop_closing)
        res = [closed_log.ravel()]
        hole_cols = []
        for hole in self.holes:
            r, c = _hole_evaluate(hole, values, self.length_scale, jacobian)
            res.append(r)
            hole_cols.append(c)
        residual = np.concatenate(res) if len(res) > 1 else res[0]
        if not jacobian:
            return residual, None
        data = crossing_data if not hole_cols else np.concatenate([crossing_data] + [c.ravel() for c in hole_cols])
        data = data[plan.permutation_t if plan.planar else plan.permutation]
        if plan.groups is not None:
            data = np.bincount(plan.groups, weights=data)
        matrix = sp.csr_matrix((data, plan.indices, plan.indptr), shape=(self.num_constraints, self.num_variables))
        matrix.has_canonical_format = True  # the plan's entries are sorted and unique: no scan for it later
        return residual, matrix


@dataclass(frozen=True, eq=False)
class _Plan:
    """Precomputed index arrays for evaluating a linkage."""

    positions: tuple[NDArray[np.int64], ...]  # crossing ids at position k of the loops sorted longest first
    bounds: tuple[int, ...]  # offsets of each position's crossings in the position-major order
    sorted_variables: NDArray[np.int64]  # (N,) variable of each crossing, position-major
    sorted_axes: NDArray[np.float64]  # (N, 3) its hinge direction
    sorted_axes_t: NDArray[np.float64]  # (3, N) the same, by component
    closing_identity: bool  # every loop_closing is the identity
    inverse_order: NDArray[np.int64]  # sorted position of each loop
    permutation: NDArray[np.int64]  # CSR entry order from the raw (position-major crossings, then holes) data
    planar: bool  # every crossing axis has z = 0 (always, as built: they are flat directions)
    permutation_t: NDArray[np.int64]  # the same, crossings' columns by component ((3, N) raveled)
    groups: NDArray[np.int64] | None  # unique CSR entry of each sorted raw entry, when duplicates exist
    indices: NDArray[np.int64]
    indptr: NDArray[np.int64]


_PLANS: "weakref.WeakKeyDictionary[Linkage, _Plan]" = weakref.WeakKeyDictionary()


def _plan_of(linkage: Linkage) -> _Plan:
    plan = _PLANS.get(linkage)
    if plan is None:
        plan = _make_plan(linkage)
        _PLANS[linkage] = plan
    return plan


def _make_plan(lk: Linkage) -> _Plan:
    lengths = np.diff(lk.loop_offsets)
    order = np.argsort(-lengths, kind="stable")  # longest first: the active loops are a prefix
    sorted_lengths = lengths[order]
    positions = tuple(
        lk.loop_offsets[order[: int((sorted_lengths > k).sum())]] + k for k in range(int(sorted_lengths.max(initial=0)))
    )
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    flat = np.concatenate(positions) if positions else np.zeros(0, dtype=np.int64)
    bounds = tuple(int(b) for b in np.cumsum([0] + [len(p) for p in positions]))
    axes = np.ascontiguousarray(lk.crossing_axes[flat], dtype=np.float64).reshape(-1, 3)
    closing_identity = bool(np.array_equal(lk.loop_closing, np.broadcast_to(np.eye(3), lk.loop_closing.shape)))
    rank = np.empty(len(flat), dtype=np.int64)  # position-major index of each crossing
    rank[flat] = np.arange(len(flat))
    # raw entries: vertex-loop crossings (3 rows each), then hole crossings (6 rows each)
    loop_of = np.repeat(np.arange(lk.num_loops), lengths)
    rows = [(3 * loop_of[:, None] + np.arange(3)).ravel()]
    cols = [np.repeat(lk.crossing_variables, 3)]
    for h, hole in enumerate(lk.holes):
        k = len(hole["variables"])
        rows.append(np.tile(3 * lk.num_loops + 6 * h + np.arange(6), k))
        cols.append(np.repeat(hole["variables"], 6))
    all_rows = np.concatenate(rows).astype(np.int64)
    all_cols = np.concatenate(cols).astype(np.int64)
    perm = np.lexsort((all_cols, all_rows))
    n_raw = 3 * len(flat)
    loops_part = perm < n_raw  # raw entry 3 c + j of crossing c is 3 rank[c] + j of the position-major data
    source = perm.copy()
    source[loops_part] = 3 * rank[perm[loops_part] // 3] + perm[loops_part] % 3
    key = all_rows[perm] * max(lk.num_variables, 1) + all_cols[perm]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    groups = None if first.all() else np.cumsum(first) - 1
    unique_rows, unique_cols = all_rows[perm][first], all_cols[perm][first]
    indptr = np.zeros(lk.num_constraints + 1, dtype=np.int64)
    np.cumsum(np.bincount(unique_rows, minlength=lk.num_constraints), out=indptr[1:])
    if max(int(indptr[-1]), lk.num_variables) < np.iinfo(np.int32).max:
        # scipy keeps int32 indices as they are; int64 ones it scans at every construction
        indptr, unique_cols = indptr.astype(np.int32), unique_cols.astype(np.int32)
    planar = bool(np.all(axes[:, 2] == 0.0))
    by_component = source.copy()  # raw entry 3 c + j -> j N + c for the crossings (c < N)
    crossing = source < n_raw
    by_component[crossing] = (source[crossing] % 3) * len(flat) + source[crossing] // 3
    return _Plan(
        positions, bounds, lk.crossing_variables[flat], axes, np.ascontiguousarray(axes.T), closing_identity,
        inverse, source, planar, by_component, groups, unique_cols, indptr,
    )


def _hole_evaluate(
    hole: Mapping[str, NDArray], values: NDArray, scale: float, jacobian: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Residual (6,) and Pluecker columns (k, 6) of one hole loop."""
    axes, points = hole["axes"], hole["points"]
    rots = rotations(axes, values[hole["variables"]])
    r_acc, t_acc = np.eye(3), np.zeros(3)
    cols = np.empty((len(axes), 6))
    for k in range(len(axes)):
        a = r_acc @ axes[k]
        p = r_acc @ points[k] + t_acc
        cols[k, :3] = a
        cols[k, 3:] = np.cross(p, a) / scale
        # compose with the rotation about the line (axes[k], points[k])
        r_k = rots[k]
        t_k = points[k] - r_k @ points[k]
        t_acc = r_acc @ t_k + t_acc
        r_acc = r_acc @ r_k
    closing = hole["closing"]
    r_tot = r_acc @ closing[:3, :3]
    t_tot = r_acc @ closing[:3, 3] + t_acc
    residual = np.concatenate([rotation_log(r_tot[None])[0], t_tot / scale])
    return residual, cols


# ------------------------------------------------------------------ construction
@dataclass(frozen=True, eq=False)
class Hinges:
    """Face adjacencies of the (glued) sheet, for placing faces by a spanning tree.

    ``T[to] = T[from] o Rot(line, rho) o G``: the line (``points``, ``axes``) is in
    ``from``'s flat frame with ``to`` on its left; ``gauges`` (H, 3, 3) are 2D
    homogeneous isometries (identity except for seams); ``variables`` -1 for fixed.
    """

    from_faces: NDArray[np.int64]
    to_faces: NDArray[np.int64]
    variables: NDArray[np.int64]
    points: NDArray[np.float64]
    axes: NDArray[np.float64]
    gauges: NDArray[np.float64]


_LINKAGES: "weakref.WeakKeyDictionary[CreasePattern, dict]" = weakref.WeakKeyDictionary()


def linkage(cp: CreasePattern, rigid_facets: bool = False) -> Linkage:
    """The linkage of ``cp`` (cached per pattern and ``rigid_facets``)."""
    cache = _LINKAGES.setdefault(cp, {})
    key = bool(rigid_facets)
    if key not in cache:
        cache[key] = _build(cp, key)
    return cache[key]


def hinges(cp: CreasePattern, rigid_facets: bool = False) -> Hinges:
    """Face adjacencies of ``cp`` with its seams (cached with the linkage)."""
    linkage(cp, rigid_facets)
    return _LINKAGES[cp][("hinges", bool(rigid_facets))]


def _iso(angle: float, tx: float, ty: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, tx], [s, c, ty], [0.0, 0.0, 1.0]])


def _seams(cp: CreasePattern) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Parse ``fabkit:seams``: pairs (S, 2), targets (S,) radians or nan, and per edge
    the partner (E,) and the gauge (E, 3, 3) placing the partner's face beside it."""
    n_e = cp.num_edges
    partner = np.full(n_e, -1, dtype=np.int64)
    gauge = np.broadcast_to(np.eye(3), (n_e, 3, 3)).copy()
    spec = cp.metadata.get(SEAM_KEY)
    if spec is None:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0), partner, gauge
    where = SEAM_KEY
    try:
        pairs = np.asarray(spec["edges"], dtype=np.int64).reshape(-1, 2)
    except (KeyError, TypeError, ValueError):
        raise InvalidPattern('seams need "edges": a list of [edge, edge] pairs', where=where) from None
    targets = np.full(len(pairs), np.nan)
    if spec.get("foldAngle") is not None:
        t = np.radians(np.asarray(spec["foldAngle"], dtype=np.float64))
        if t.shape != (len(pairs),):
            raise InvalidPattern(f"seams have {len(pairs)} pairs but {t.size} fold angles", where=where)
        targets = t
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_e):
        raise InvalidPattern(f"seam edges must be in [0, {n_e}), got {pairs.tolist()}", where=where)
    flat = pairs.ravel()
    if len(np.unique(flat)) != len(flat):
        raise InvalidPattern(f"an edge is glued twice in seams {pairs.tolist()}", edges=flat, where=where)
    ef = cp.edges_faces
    one_sided = (ef >= 0).sum(axis=1) == 1
    bad = flat[~(one_sided[flat] & (cp.edges_assignment[flat] == "B"))]
    if len(bad):
        raise InvalidPattern(
            f"seam edges {index_list(bad)} must be boundary (B) edges with one face", edges=bad, where=where
        )
    xy = cp.vertices_coords
    lengths = cp.edges_length
    scale = max(1.0, float(np.ptp(xy, axis=0).max()))
    for a, b in pairs:
        if abs(lengths[a] - lengths[b]) > 1e-9 * scale:
            raise InvalidPattern(
                f"seam edges {a} and {b} differ in length ({lengths[a]:.12g} vs {lengths[b]:.12g})",
                edges=(a, b),
                where=where,
            )
        for e, f in ((a, b), (b, a)):
            partner[e] = f
            # placed as: f's face on the other side of e, so its endpoints swap orientation
            e0, e1 = cp.edges_vertices[e]
            f0, f1 = cp.edges_vertices[f]
            e_left = ef[e, 0] >= 0
            f_left = ef[f, 0] >= 0
            src = (f0, f1) if e_left != f_left else (f1, f0)  # src[i] lands on (e0, e1)[i]
            p, q = xy[src[0]], xy[src[1]]
            u, v = xy[e0], xy[e1]
            ang = np.arctan2(*(v - u)[::-1]) - np.arctan2(*(q - p)[::-1])
            g = _iso(ang, 0.0, 0.0)
            t = u - g[:2, :2] @ p
            gauge[e] = _iso(ang, t[0], t[1])
    return pairs, targets, partner, gauge


def _build(cp: CreasePattern, rigid_facets: bool) -> Linkage:
    n_v, n_e = cp.num_vertices, cp.num_edges
    xy = cp.vertices_coords
    ev = cp.edges_vertices
    ef = cp.edges_faces
    assign = cp.edges_assignment
    boundary = cp.boundary_edges
    fans = cp.vertex_fans
    pairs, seam_targets, partner, gauge = _seams(cp)
    _refuse_creases_inside_faces(cp)

    # variables: free interior edges, then one per seam pair
    interior = ~boundary
    fixed = interior & np.isin(assign, list(FREE_ASSIGNMENTS)) if rigid_facets else np.zeros(n_e, dtype=bool)
    free = np.flatnonzero(interior & ~fixed)
    var_of_edge = np.full(n_e, -1, dtype=np.int64)
    var_of_edge[free] = np.arange(len(free))
    seam_vars = len(free) + np.arange(len(pairs))
    if len(pairs):
        var_of_edge[pairs[:, 0]] = seam_vars
        var_of_edge[pairs[:, 1]] = seam_vars
    variable_edges = np.concatenate([free, pairs[:, 0]]).astype(np.int64)
    variable_partners = np.concatenate([np.full(len(free), -1), pairs[:, 1]]).astype(np.int64)
    targets = np.concatenate([np.full(len(free), np.nan), seam_targets])

    fan_dir = np.column_stack([np.cos(fans.directions), np.sin(fans.directions), np.zeros(len(fans.directions))])
    on_boundary = np.zeros(n_v, dtype=bool)
    on_boundary[ev[boundary].ravel()] = True

    # -- plain interior vertices: whole fans, vectorised
    plain = np.flatnonzero(~on_boundary & (fans.degrees > 0))
    starts, ends = fans.offsets[plain], fans.offsets[plain + 1]
    slot = _ranges(starts, ends)
    keep = var_of_edge[fans.edges[slot]] >= 0
    loop_len = np.add.reduceat(keep.astype(np.int64), np.r_[0, np.cumsum(ends - starts)[:-1]]) if len(plain) else np.zeros(0, dtype=np.int64)
    cross_var = [var_of_edge[fans.edges[slot[keep]]]]
    cross_axis = [fan_dir[slot[keep]]]
    loop_vertex = [plain[loop_len > 0]]
    lengths = [loop_len[loop_len > 0]]
    closing = [np.broadcast_to(np.eye(3), (int((loop_len > 0).sum()), 3, 3))]
    n_closed_loops = len(plain)

    # -- boundary vertices: wedges between boundary edges, glued across seams
    wedges: dict[tuple[int, int], tuple[list[int], int]] = {}  # (vertex, start edge) -> (interior edges, end edge)
    for v in np.flatnonzero(on_boundary):
        sl = fans.of(int(v))
        edges = fans.edges[sl]
        d = len(edges)
        bpos = [i for i in range(d) if boundary[edges[i]]]
        for i in bpos:
            e = int(edges[i])
            left = ef[e, 0] if ev[e, 0] == v else ef[e, 1]
            if left < 0:
                continue  # no paper counter-clockwise of this boundary edge
            inner, j = [], (i + 1) % d
            while not boundary[edges[j]]:
                inner.append(int(sl.start + j))
                j = (j + 1) % d
            wedges[(int(v), e)] = (inner, int(edges[j]))

    def walk(v: int, e: int):
        """Follow wedges from (v, e) across seams; yields crossings in one unrolled frame."""
        u = np.eye(3)
        out_var, out_axis, out_point = [], [], []
        visited = []
        while True:
            visited.append((v, e))
            inner, end = wedges[(v, e)]
            for s in inner:
                var = var_of_edge[fans.edges[s]]
                if var >= 0:
                    out_var.append(var)
                    out_axis.append(u[:2, :2] @ fan_dir[s, :2])
                    out_point.append(u @ np.r_[xy[v], 1.0])
            if partner[end] < 0:
                return visited, (v, end), out_var, out_axis, out_point, u
            # cross the seam hinge along `end`, out of v
            w = ev[end, 1] if ev[end, 0] == v else ev[end, 0]
            direction = (xy[w] - xy[v]) / np.linalg.norm(xy[w] - xy[v])
            out_var.append(var_of_edge[end])
            out_axis.append(u[:2, :2] @ direction)
            out_point.append(u @ np.r_[xy[v], 1.0])
            f = int(partner[end])
            g = gauge[end]  # places f's face beside `end`
            # the vertex of f that lands on v
            f0, f1 = ev[f]
            v_next = int(f0) if np.allclose(g[:2, :2] @ xy[f0] + g[:2, 2], xy[v], atol=1e-9 * _scale(xy)) else int(f1)
            u = u @ g
            v, e = v_next, f
            if (v, e) == visited[0]:
                return visited, None, out_var, out_axis, out_point, u

    seen: set[tuple[int, int]] = set()
    chains: dict[tuple[int, int], tuple] = {}
    # chains start at a wedge whose start edge is a true boundary edge
    for (v, e) in wedges:
        if partner[e] >= 0:
            continue
        visited, end, vars_, axes_, points_, u = walk(v, e)
        seen.update(visited)
        chains[(v, e)] = (end, vars_, axes_, points_, u)
    # the rest close up around glued interior vertices
    for (v, e) in wedges:
        if (v, e) in seen:
            continue
        visited, end, vars_, axes_, points_, u = walk(v, e)
        seen.update(visited)
        if end is not None:
            vs = source_id(cp, "vertices", v)
            raise InvalidPattern(f"seams around vertex {vs} do not close", vertices=(vs,))
        n_closed_loops += 1
        rot = np.eye(3)
        rot[:2, :2] = u[:2, :2]
        if vars_ or not np.allclose(rot, np.eye(3), atol=1e-12):
            cross_var.append(np.asarray(vars_, dtype=np.int64))
            cross_axis.append(np.column_stack([np.asarray(axes_).reshape(-1, 2), np.zeros(len(vars_))]))
            loop_vertex.append(np.array([min(x[0] for x in visited)]))
            lengths.append(np.array([len(vars_)]))
            closing.append(rot[None])

    # -- boundary cycles (rings of faces along each rim)
    rings = []
    done: set[tuple[int, int]] = set()
    for start in chains:
        if start in done:
            continue
        u_ring = np.eye(3)
        r_var, r_axis, r_point = [], [], []
        key = start
        while key not in done:
            done.add(key)
            end, vars_, axes_, points_, u = chains[key]
            for var, a, p in zip(vars_, axes_, points_):
                r_var.append(var)
                r_axis.append(u_ring[:2, :2] @ a)
                r_point.append(u_ring @ p)
            u_ring = u_ring @ u
            v_end, e_end = end
            w = int(ev[e_end, 1] if ev[e_end, 0] == v_end else ev[e_end, 0])
            key = (w, int(e_end))
            if key not in chains:
                es, ws = source_id(cp, "edges", int(e_end)), source_id(cp, "vertices", w)
                raise InvalidPattern(f"boundary at edge {es} does not continue at vertex {ws}", edges=(es,))
        if key != start:
            vs = source_id(cp, "vertices", start[0])
            raise InvalidPattern(f"boundary cycle through vertex {vs} is not simple", vertices=(vs,))
        rings.append((r_var, r_axis, r_point, u_ring))

    # -- topology: the loops must generate every loop of faces (genus 0, connected)
    n_faces = cp.num_faces
    dual = np.flatnonzero(interior)
    n_dual = len(dual) + len(pairs)
    if n_faces and n_dual:
        fa = np.concatenate([ef[dual, 0], ef[pairs[:, 0]].max(axis=1)])
        fb = np.concatenate([ef[dual, 1], ef[pairs[:, 1]].max(axis=1)])
        graph = sp.coo_matrix((np.ones(n_dual), (fa, fb)), shape=(n_faces, n_faces))
        n_comp = int(sp.csgraph.connected_components(graph, directed=False)[0])
    else:
        n_comp = n_faces
    if n_comp > 1:
        raise InvalidPattern(
            f"the sheet falls into {n_comp} pieces joined by no hinge; fabkit.rigid.fold folds each "
            "piece on its own (fabkit.rigid.sheets)"
        )
    cycle_rank = n_dual - n_faces + 1
    expected = n_closed_loops + max(len(rings) - 1, 0)
    if cycle_rank != expected:
        raise InvalidPattern(
            f"unsupported topology: {cycle_rank} independent face loops but {n_closed_loops} vertex loops "
            f"and {max(len(rings) - 1, 0)} hole loops (a glued surface of genus > 0 or non-manifold seams)"
        )

    # drop the ring with most crossings (any one is implied by all the others)
    holes = []
    if len(rings) > 1:
        drop = int(np.argmax([len(r[0]) for r in rings]))
        for i, (r_var, r_axis, r_point, u_ring) in enumerate(rings):
            if i == drop:
                continue
            k = len(r_var)
            closing4 = np.eye(4)
            closing4[:2, :2] = u_ring[:2, :2]
            closing4[:2, 3] = u_ring[:2, 2]
            holes.append(
                {
                    "variables": np.asarray(r_var, dtype=np.int64),
                    "axes": np.column_stack([np.asarray(r_axis).reshape(-1, 2), np.zeros(k)]),
                    "points": np.column_stack([np.asarray(r_point).reshape(-1, 3)[:, :2], np.zeros(k)]),
                    "closing": closing4,
                }
            )

    lengths_all = np.concatenate(lengths).astype(np.int64)
    offsets = np.zeros(len(lengths_all) + 1, dtype=np.int64)
    np.cumsum(lengths_all, out=offsets[1:])
    lk = Linkage(
        crease_pattern=cp,
        rigid_facets=rigid_facets,
        variable_edges=_ro(variable_edges),
        variable_partners=_ro(variable_partners),
        seam_targets=_ro(targets),
        loop_offsets=_ro(offsets),
        loop_vertices=_ro(np.concatenate(loop_vertex).astype(np.int64)),
        loop_closing=_ro(np.concatenate(closing).reshape(-1, 3, 3)),
        crossing_variables=_ro(np.concatenate(cross_var).astype(np.int64)),
        crossing_axes=_ro(np.concatenate(cross_axis).reshape(-1, 3)),
        holes=tuple(holes),
        length_scale=_scale(xy),
    )
    _LINKAGES.setdefault(cp, {})[("hinges", rigid_facets)] = _hinges(cp, var_of_edge, pairs, gauge)
    return lk


def _refuse_creases_inside_faces(cp: CreasePattern) -> None:
    """Refuse creases with one face on both sides: they end inside that face and cannot fold.

    Such an edge hangs into a face from one end (or floats in it); a rigid face
    holds it flat, so its target cannot be reached. In a drawing it is usually a
    line that stops just short of the vertex it should meet.
    """
    ef = cp.edges_faces
    inside = (ef[:, 0] == ef[:, 1]) & (ef[:, 0] >= 0) & ~cp.boundary_edges
    crease = np.isin(cp.edges_assignment, list(CREASE_ASSIGNMENTS)) & (np.abs(cp.edges_foldAngle) > 0)
    bad = np.flatnonzero(inside & crease)
    if not len(bad):
        return
    e = int(bad[0])
    degree = np.bincount(cp.edges_vertices.ravel(), minlength=cp.num_vertices)
    ends = cp.edges_vertices[e]
    v = int(ends[np.argmin(degree[ends])])
    xy = cp.vertices_coords
    gap = np.linalg.norm(xy - xy[v], axis=1)
    gap[v] = np.inf
    w = int(np.argmin(gap))
    es, vs, ws = (source_ids(cp, "edges", bad), source_id(cp, "vertices", v), source_id(cp, "vertices", w))
    face = source_id(cp, "faces", int(ef[e, 0]))
    raise InvalidPattern(
        f"creases {index_list(es)} have face {face} on both sides: edge {int(es[0])} "
        f"({cp.edges_assignment[e]}) ends inside the face at vertex {vs} ({xy[v, 0]:.6g}, {xy[v, 1]:.6g}), "
        f"{gap[w]:.3g} from vertex {ws}, and a rigid face cannot fold along it; draw it to the vertex it "
        "should meet, or read the drawing with a larger tolerance",
        edges=es,
        vertices=(vs,),
        faces=(face,),
    )


def _hinges(cp: CreasePattern, var_of_edge: NDArray, pairs: NDArray, gauge: NDArray) -> Hinges:
    xy = cp.vertices_coords
    ev, ef = cp.edges_vertices, cp.edges_faces
    inner = np.flatnonzero(~cp.boundary_edges)
    # T_L = T_R o Rot(d, rho): line from vertex 0 to 1 with the left face on its left
    p0, p1 = xy[ev[inner, 0]], xy[ev[inner, 1]]
    d = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1)[:, None]
    fr, to = list(ef[inner, 1]), list(ef[inner, 0])
    points, axes, vars_ = [p0], [d], [var_of_edge[inner]]
    gauges = [np.broadcast_to(np.eye(3), (len(inner), 3, 3))]
    for a, b in pairs:
        fa, fb = int(ef[a].max()), int(ef[b].max())
        a0, a1 = ev[a]
        # direction along a with fa on its right (fb lands on its left)
        start, stop = (a1, a0) if ef[a, 0] >= 0 else (a0, a1)
        dd = (xy[stop] - xy[start]) / np.linalg.norm(xy[stop] - xy[start])
        fr.append(fa)
        to.append(fb)
        points.append(xy[start][None])
        axes.append(dd[None])
        vars_.append(np.array([var_of_edge[a]]))
        gauges.append(gauge[a][None])
    points3 = np.column_stack([np.concatenate(points), np.zeros(sum(len(p) for p in points))])
    axes3 = np.column_stack([np.concatenate(axes), np.zeros(len(points3))])
    # both directions, so a tree can be grown from any face
    fr_a, to_a = np.asarray(fr, dtype=np.int64), np.asarray(to, dtype=np.int64)
    g = np.concatenate(gauges)
    return Hinges(fr_a, to_a, np.concatenate(vars_).astype(np.int64), points3, axes3, g)


def _ranges(starts: NDArray, ends: NDArray) -> NDArray[np.int64]:
    """Concatenated ``arange(s, e)`` for each pair (vectorised)."""
    lengths = ends - starts
    if len(lengths) == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.repeat(starts - np.r_[0, np.cumsum(lengths)[:-1]], lengths)
    return np.arange(int(lengths.sum())) + offsets


def _scale(xy: NDArray) -> float:
    return max(float(np.ptp(xy, axis=0).max()) if len(xy) else 1.0, 1e-300)


def _ro(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a
