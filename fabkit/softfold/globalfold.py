"""Global folding: assembling local folds with linear rotation-invariant coordinates (Sec. 4.2).

Every *node* carries a folding operation and a frame. Nodes are the mesh
vertices, except that a vertex where fold hints meet (two hints, or three or
more hint edges) is split into one node per incident edge -- the paper's
"infinitely small hole" -- so that each copy can follow its own hint. A node's
*domain* is a set of triangles: a vertex's one-ring, or for the copy on edge
``e`` the one or two triangles on ``e``. Two nodes are neighbours when their
domains share a triangle, and the shared triangles are the wedge over which
their local folds are matched.

Encoding: ``c_ab = F_a(p_b) - p_a`` (the neighbour's offset in ``a``'s local
fold) and ``Q_ab``, the best rotation taking ``b``'s local fold of the shared
wedge onto ``a``'s (shape matching, with the folded triangle normals as
extra directions so that flat wedges still fix the rotation). The wedge is
the same for both orders, so ``Q_ba = Q_ab^T`` and one frame equation per
pair suffices. Reconstruction solves two sparse least-squares problems:

- frames: ``C_b = C_a Q_ab`` for every pair, the anchor node's frame fixed to
  the identity. The normal matrix is a connection Laplacian whose numbers
  change with the fold field (its pattern does not). For a developable fold
  field the frames of a breadth-first tree are already the solution. Else,
  on small meshes, it is factored afresh by SuperLU in a fill-reducing order
  computed once per mesh; on large ones (from :data:`MULTILEVEL_MIN_NODES`
  nodes) it is solved by conjugate gradients preconditioned with an
  aggregation multigrid whose coarse spaces are built from local frames
  (:mod:`fabkit.softfold.multilevel`), in time linear in the mesh. The
  frames are then projected to the nearest rotations. See :func:`solve_frames`.
- positions: ``v_b - v_a = C_a c_ab`` for every ordered pair. The normal
  matrix is the graph Laplacian with pinned nodes eliminated and stitched
  vertices merged into one unknown: factored once per mesh (SuperLU).

Vertex positions are the means of their nodes'.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import splu

from fabkit.errors import InputError
from fabkit.model import readonly
from fabkit.softfold import multilevel
from fabkit.softfold.mesh import SheetMesh
from fabkit.softfold.operations import fold_points
from fabkit.softfold.rotations import matching_rotations, nearest_rotations
from fabkit.threads import single_threaded_blas

FrameSolver = Literal["auto", "pcg", "direct", "multilevel"]
FRAME_SOLVERS = ("auto", "pcg", "direct", "multilevel")

CG_TOLERANCE = 1e-9
"""Conjugate gradients stop when the preconditioned residual (about the error
of the frames) is below this share of every node's frame scale (see
:func:`_small_against_frames`)."""
CG_MAX_ITERATIONS = 500
CG_RESTART = 1e-3
"""Preconditioned residual at which the ``"pcg"`` preconditioner's frame field is renewed."""
AUTO_REFINE_ITERATIONS = 20
"""In ``"auto"`` mode, CG iterations preconditioned by an earlier LU allowed before
a new factorization."""
NESTED_DISSECTION_MIN_NODES = 30_000
"""From this many nodes the frame matrix is factored in nested-dissection order
(measured at 25,000 nodes: on a par with minimum degree; at 50,000: twice as fast)."""
MULTILEVEL_MIN_NODES = 10_000
"""From this many nodes ``"auto"`` solves the frames by multigrid instead of a sparse LU.
Measured on the water-bomb sheets of ``benchmarks/softfold.py``: the first fold costs
the same at 5,800 nodes (150 ms), multigrid is 17% faster at 11,000 and 33% at 21,500;
a re-solve preconditioned by the first fold's LU is 10% faster at 11,000, as fast at
21,500."""
MULTILEVEL_TOLERANCE = 2e-9
"""The multigrid solve stops when every node's estimated error is below this times
(a lower bound of) the smallest singular value of its frame, about the error of the
projected rotation. Measured against the direct solve on the maps of
``benchmarks/softfold.py`` at 30,000 nodes: estimates short of the error by up to
2.3 times, projected rotations within 1.9 times this (5.7e-10 to 3.8e-9)."""
MULTILEVEL_MAX_ITERATIONS = 200
TREE_EXACT_TOLERANCE = 1e-11
"""The breadth-first frames are taken as the solution when every pair's equation
holds to this (a developable field; rounding along the tree is about 1e-15 a step)."""
CYCLE_SAMPLE = 256
"""Triangles whose rotation cycles are checked before the breadth-first frames are
composed (one that does not close rules them out)."""
BATCH = 4096
"""Pairs or nodes per batch in the elementwise stages (local folds, matching
rotations, polar factors): a batch's temporaries stay in cache (measured at
234,000 pairs: 1.3 s in one batch, 0.62 s in batches of 4,096)."""


def _splu(matrix: sp.spmatrix):
    """SuperLU of a symmetric positive definite matrix (symmetric ordering, no pivoting)."""
    return splu(
        sp.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    )


@dataclass(frozen=True, eq=False)
class FoldingGraph:
    """Nodes, their pairs and shared wedges, and the factored position system of a mesh.

    Attributes:
        mesh: the sheet.
        node_vertex: (N,) mesh vertex of each node; nodes ``0..V-1`` are the
            vertices themselves (or the first copy of a split vertex).
        node_own_hint: (N,) for a copy, the hint of its edge (-1 if none); -2
            for a node that is a whole vertex.
        node_edge_alpha: (N,) for a copy, the direction of its edge (radians).
        pairs: (P, 2) neighbouring nodes, ``pairs[:, 0] < pairs[:, 1]``.
        pair_triangles: (P, 2) the shared triangles, -1 where only one.
        pair_weights: (P,) weight of each pair's equations (shared area over mean).
        anchor: the node whose frame (and, without pins, position) is fixed.
    """

    mesh: SheetMesh
    node_vertex: NDArray[np.int64]
    node_own_hint: NDArray[np.int64]
    node_edge_alpha: NDArray[np.float64]
    pairs: NDArray[np.int64]
    pair_triangles: NDArray[np.int64]
    pair_weights: NDArray[np.float64]
    anchor: int

    @property
    def num_nodes(self) -> int:
        return len(self.node_vertex)

    @cached_property
    def split_vertices(self) -> NDArray[np.int64]:
        """Vertices that have more than one node."""
        return readonly(np.unique(self.node_vertex[self.mesh.num_vertices :]))

    # ----------------------------------------------------------- factors
    @cached_property
    def frame_laplacian(self) -> tuple[NDArray[np.int64], object]:
        """Free nodes (all but the anchor) and the SuperLU of their weighted graph Laplacian."""
        n = self.num_nodes
        free = np.flatnonzero(np.arange(n) != self.anchor)
        return free, _splu(_reduced_laplacian(self.pairs, self.pair_weights, n, self.anchor))

    @cached_property
    def frame_order(self) -> NDArray[np.int64]:
        """Position (N - 1,) of each free node in the frame system's fill-reducing order.

        SuperLU's minimum-degree order of the frame Laplacian (its ``perm_c``)
        below :data:`NESTED_DISSECTION_MIN_NODES` nodes, a geometric nested
        dissection (:func:`nested_dissection`) from there on. The 3x3 blocks
        of the frame matrix share the Laplacian's pattern; see
        :class:`_FrameStructure`.
        """
        free, lap = self.frame_laplacian
        if len(free) < NESTED_DISSECTION_MIN_NODES:
            return lap.perm_c
        adjacency = _laplacian(self.pairs, self.pair_weights, self.num_nodes).tocsr()[free][:, free]
        order = nested_dissection(adjacency, self.mesh.points[self.node_vertex[free]])
        position = np.empty(len(order), dtype=np.int64)
        position[order] = np.arange(len(order))
        return readonly(position)

    @cached_property
    def frame_structure(self) -> "_FrameStructure":
        return _FrameStructure.build(self, self.frame_order)

    @cached_property
    def node_points(self) -> NDArray[np.float64]:
        """(N, 2) flat position of each node (its vertex's)."""
        return readonly(self.mesh.points[self.node_vertex])

    @cached_property
    def pair_wedges(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each pair's wedge: corners (P, 6, 2) of its one or two shared triangles and their
        areas (P, 2), 0 where absent."""
        tris = self.pair_triangles
        corners = self.mesh.triangles[np.maximum(tris, 0)]
        points = self.mesh.points[corners].reshape(len(tris), 6, 2)
        return readonly(points), readonly(self.mesh.triangles_area[np.maximum(tris, 0)] * (tris >= 0))

    @cached_property
    def multilevel_structure(self) -> multilevel.MultilevelStructure:
        """Aggregates of the node graph, level by level, for the multigrid frame solve (the anchor alone)."""
        return multilevel.MultilevelStructure.build(
            self.pairs, self.pair_weights, self.num_nodes, [self.anchor]
        )

    @cached_property
    def node_weights(self) -> NDArray[np.float64]:
        """(N,) sum of the weights of each node's pairs: the frame matrix's diagonal."""
        a, b, w, n = self.pairs[:, 0], self.pairs[:, 1], self.pair_weights, self.num_nodes
        return readonly(np.bincount(a, w, minlength=n) + np.bincount(b, w, minlength=n))

    def uses_multilevel(self, frame_solver: FrameSolver) -> bool:
        """Whether ``frame_solver`` solves this graph's frames by multigrid (``"auto"``: by size)."""
        by_size = frame_solver == "auto" and self.num_nodes >= MULTILEVEL_MIN_NODES
        return frame_solver == "multilevel" or by_size

    def prepare(self, frame_solver: FrameSolver = "auto") -> None:
        """Compute now what every fold with ``frame_solver`` reuses (the position factor, and the
        frame solver's orderings, factors or aggregates), so that folds only solve."""
        _check_solver(frame_solver)
        self.position_system
        self.bfs_levels
        if self.uses_multilevel(frame_solver):
            self.multilevel_structure.prepare()
        else:
            self.frame_laplacian
            self.frame_structure

    @cached_property
    def position_system(self) -> "_PositionSystem":
        return _PositionSystem.build(self)

    @cached_property
    def bfs_levels(self) -> tuple[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]], ...]:
        """Breadth-first tree from the anchor, level by level: (nodes, their parents, the pair joining them)."""
        from scipy.sparse.csgraph import breadth_first_order

        n = self.num_nodes
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        graph = sp.csr_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])), shape=(n, n))
        order, pred = breadth_first_order(graph, self.anchor, directed=False, return_predecessors=True)
        if len(order) != n:
            missing = np.setdiff1d(np.arange(n), order)
            raise InputError(
                f"the sheet falls apart into pieces (vertex {int(self.node_vertex[missing[0]])} is not "
                "connected to the rest)"
            )
        keys = a * n + b  # sorted: pairs are built in key order
        levels = []
        frontier_known = np.zeros(n, dtype=bool)
        frontier_known[self.anchor] = True
        remaining = order[1:]
        while len(remaining):
            ready = frontier_known[pred[remaining]]
            nodes = remaining[ready]
            parents = pred[nodes]
            pair = np.searchsorted(keys, np.minimum(nodes, parents) * n + np.maximum(nodes, parents))
            levels.append((nodes, parents, pair))
            frontier_known[nodes] = True
            remaining = remaining[~ready]
        return tuple(levels)


def nested_dissection(adjacency: sp.csr_matrix, points: NDArray[np.float64], leaf: int = 32) -> NDArray[np.int64]:
    """A geometric nested-dissection elimination order (n,) of a planar graph (n x n pattern, points (n, 2)).

    Halves the nodes at the median of their longer extent; the nodes of the
    lower half with a neighbour in the upper half are the separator, ordered
    after both halves, which are ordered the same way down to ``leaf`` nodes
    (kept in index order). On a 2D mesh this bounds the fill of a sparse LU
    by ``O(n log n)``; minimum degree does as well in theory but, measured on
    the frame systems, factors half as fast at 50,000 nodes.
    """
    adjacency = (sp.csr_matrix(adjacency) != 0).astype(np.int8)  # the pattern (weights may be below 1)
    inset = np.zeros(adjacency.shape[0], dtype=np.int8)
    parts: list[NDArray[np.int64]] = []

    def dissect(nodes: NDArray[np.int64]) -> None:
        if len(nodes) <= leaf:
            parts.append(nodes)
            return
        p = points[nodes]
        axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
        low = p[:, axis] < np.median(p[:, axis])
        lower, upper = nodes[low], nodes[~low]
        inset[upper] = 1
        on_separator = (adjacency[lower] @ inset) > 0
        inset[upper] = 0
        rest, separator = lower[~on_separator], lower[on_separator]
        if len(rest) == 0 or len(upper) == 0:  # no split (coincident coordinates): keep as one part
            parts.append(nodes)
            return
        dissect(rest)
        dissect(upper)
        parts.append(separator)

    dissect(np.arange(adjacency.shape[0]))
    return np.concatenate(parts)


def _reduced_laplacian(pairs: NDArray, weights: NDArray, n: int, fixed: int) -> sp.csc_matrix:
    """The weighted graph Laplacian without the row and column of node ``fixed``: (n - 1) x (n - 1), CSC."""
    a, b = pairs[:, 0], pairs[:, 1]
    deg = np.bincount(a, weights, minlength=n) + np.bincount(b, weights, minlength=n)
    keep = np.arange(n) != fixed
    index = np.cumsum(keep) - 1
    inner = (a != fixed) & (b != fixed)
    ia, ib, w = index[a[inner]], index[b[inner]], weights[inner]
    diag = np.arange(n - 1)
    values, rows, cols = np.r_[deg[keep], -w, -w], np.r_[diag, ia, ib], np.r_[diag, ib, ia]
    return sp.csc_matrix((values, (rows, cols)), shape=(n - 1, n - 1))


def _laplacian(pairs: NDArray, weights: NDArray, n: int) -> sp.csr_matrix:
    a, b = pairs[:, 0], pairs[:, 1]
    off = sp.coo_matrix((np.r_[weights, weights], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
    deg = np.asarray(off.sum(axis=1)).ravel()
    return (sp.diags(deg) - off).tocsr()


# ------------------------------------------------------------ graph build
def _starts(sorted_values: NDArray) -> NDArray[np.bool_]:
    """True where a run of equal values begins in a sorted array."""
    out = np.ones(len(sorted_values), dtype=bool)
    out[1:] = sorted_values[1:] != sorted_values[:-1]
    return out


def build_graph(mesh: SheetMesh) -> FoldingGraph:
    """Split hint junctions into copies and find every pair of nodes and their shared wedge."""
    V, E = mesh.num_vertices, len(mesh.edges)
    hint_edges = np.flatnonzero(mesh.edges_hint >= 0)
    ends = mesh.edges[hint_edges].ravel()
    hints_at = np.repeat(mesh.edges_hint[hint_edges], 2)
    hint_degree = np.bincount(ends, minlength=V)
    distinct = np.bincount(np.unique(ends * (mesh.num_hints + 1) + hints_at) // (mesh.num_hints + 1), minlength=V)
    split = np.flatnonzero((distinct >= 2) | (hint_degree >= 3))
    is_split = np.zeros(V, dtype=bool)
    is_split[split] = True

    # copies: one per edge incident to a split vertex
    ev = np.r_[mesh.edges[:, 0], mesh.edges[:, 1]]
    eo = np.r_[mesh.edges[:, 1], mesh.edges[:, 0]]
    eid = np.r_[np.arange(E), np.arange(E)]
    sel = is_split[ev]
    cv, co, ce = ev[sel], eo[sel], eid[sel]
    order = np.lexsort((ce, cv))
    cv, co, ce = cv[order], co[order], ce[order]
    first = _starts(cv)
    copy_node = np.empty(len(cv), dtype=np.int64)
    copy_node[first] = cv[first]
    copy_node[~first] = V + np.arange(int((~first).sum()))
    n_nodes = V + int((~first).sum())
    node_vertex = np.r_[np.arange(V), cv[~first]]
    node_own = np.full(n_nodes, -2, dtype=np.int64)
    node_own[copy_node] = mesh.edges_hint[ce]
    node_alpha = np.zeros(n_nodes)
    d = mesh.points[co] - mesh.points[cv]
    node_alpha[copy_node] = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)

    # node -> triangle incidence (domains)
    tri_of_corner = np.repeat(np.arange(mesh.num_triangles), 3)
    corner_vertex = mesh.triangles.ravel()
    regular = ~is_split[corner_vertex]
    inc_node = [corner_vertex[regular]]
    inc_tri = [tri_of_corner[regular]]
    et = mesh.edges_triangles[ce]  # (C, 2)
    for side in (0, 1):
        ok = et[:, side] >= 0
        inc_node.append(copy_node[ok])
        inc_tri.append(et[ok, side])
    inc_node = np.concatenate(inc_node)
    inc_tri = np.concatenate(inc_tri)

    # pairs of nodes sharing a triangle, with the shared triangles
    order = np.lexsort((inc_node, inc_tri))
    inc_node, inc_tri = inc_node[order], inc_tri[order]
    starts = np.flatnonzero(_starts(inc_tri))
    sizes = np.diff(np.r_[starts, len(inc_tri)])
    pa, pb, pt = [], [], []
    for k in np.unique(sizes):
        first_ = starts[sizes == k]
        members = inc_node[first_[:, None] + np.arange(k)[None, :]]  # (G, k), sorted per row
        tri = inc_tri[first_]
        for i, j in itertools.combinations(range(k), 2):
            pa.append(members[:, i])
            pb.append(members[:, j])
            pt.append(tri)
    pa, pb, pt = np.concatenate(pa), np.concatenate(pb), np.concatenate(pt)
    key = pa * n_nodes + pb
    order = np.lexsort((pt, key))
    key, pt = key[order], pt[order]
    first = np.flatnonzero(_starts(key))
    counts = np.diff(np.r_[first, len(key)])
    if counts.max(initial=0) > 2:
        bad = int(key[first[np.argmax(counts)]] // n_nodes)
        raise InputError(f"the mesh is not a manifold near vertex {int(node_vertex[bad])}")
    pairs = np.column_stack([key[first] // n_nodes, key[first] % n_nodes])
    pair_tris = np.full((len(first), 2), -1, dtype=np.int64)
    pair_tris[:, 0] = pt[first]
    two = counts == 2
    pair_tris[two, 1] = pt[first[two] + 1]

    area = mesh.triangles_area
    shared = area[pair_tris[:, 0]] + np.where(pair_tris[:, 1] >= 0, area[np.maximum(pair_tris[:, 1], 0)], 0.0)
    weights = shared / shared.mean()

    centre = (mesh.points[mesh.triangles].mean(axis=1) * area[:, None]).sum(axis=0) / area.sum()
    candidates = np.flatnonzero(~is_split)
    anchor = int(candidates[np.argmin(np.linalg.norm(mesh.points[candidates] - centre, axis=1))])
    return FoldingGraph(
        mesh,
        readonly(node_vertex),
        readonly(node_own),
        readonly(node_alpha),
        readonly(pairs),
        readonly(pair_tris),
        readonly(weights),
        anchor,
    )


# --------------------------------------------------------- position system
@dataclass(frozen=True, eq=False)
class _PositionSystem:
    """Factored normal equations of ``v_b - v_a = C_a c_ab`` over unknown classes."""

    node_class: NDArray[np.int64]  # (N,) unknown of each node
    free: NDArray[np.int64]  # classes solved for
    fixed: NDArray[np.int64]  # classes held (pins, or the anchor)
    fixed_values: NDArray[np.float64]  # (F, 3)
    coupling: sp.csr_matrix  # L[free, fixed]
    factor: object
    scale: float = 1.0  # the factor is of L[free, free] / scale

    @classmethod
    def build(cls, graph: FoldingGraph) -> "_PositionSystem":
        mesh = graph.mesh
        n = graph.num_nodes
        if not len(mesh.stitch_pairs) and not len(mesh.pin_vertices):
            # one unknown per node, the anchor fixed: the matrix is twice the frame Laplacian (factored)
            free, lu = graph.frame_laplacian
            a, b, w = graph.pairs[:, 0], graph.pairs[:, 1], graph.pair_weights
            at_anchor = (a == graph.anchor) | (b == graph.anchor)
            other = np.where(a[at_anchor] == graph.anchor, b[at_anchor], a[at_anchor])
            index = np.cumsum(np.arange(n) != graph.anchor) - 1
            coupling = sp.csr_matrix(
                (-2.0 * w[at_anchor], (index[other], np.zeros(len(other), dtype=np.int64))), shape=(n - 1, 1)
            )
            values = np.r_[mesh.points[graph.node_vertex[graph.anchor]], 0.0][None, :]
            return cls(np.arange(n), free, np.array([graph.anchor]), values, coupling, lu, 0.5)
        # stitched vertices share one unknown: union of their (first) nodes
        links = mesh.stitch_pairs
        if len(links):
            g = sp.coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
            from scipy.sparse.csgraph import connected_components

            _, node_class = connected_components(g, directed=False)
        else:
            node_class = np.arange(n)
        n_cls = int(node_class.max()) + 1
        P = sp.csr_matrix((np.ones(n), (np.arange(n), node_class)), shape=(n, n_cls))
        lap = (P.T @ _laplacian(graph.pairs, 2.0 * graph.pair_weights, n) @ P).tocsr()
        if len(mesh.pin_vertices):
            target = np.full((mesh.num_vertices, 3), np.nan)
            target[mesh.pin_vertices] = mesh.pin_positions
            pinned_nodes = np.flatnonzero(np.isfinite(target[graph.node_vertex, 0]))
            targets = target[graph.node_vertex[pinned_nodes]]
            fixed, first = np.unique(node_class[pinned_nodes], return_index=True)
            values = targets[first]
            spread = np.abs(targets - values[np.searchsorted(fixed, node_class[pinned_nodes])]).max()
            if spread > 1e-9 * max(1.0, float(np.abs(targets).max())):
                raise InputError("pins that stitching joins into one point have different targets")
        else:
            fixed = np.array([node_class[graph.anchor]])
            values = np.r_[mesh.points[graph.node_vertex[graph.anchor]], 0.0][None, :]
        free = np.setdiff1d(np.arange(n_cls), fixed)
        lap_ff = lap[free][:, free]
        return cls(node_class, free, fixed, values, lap[free][:, fixed].tocsr(), _splu(lap_ff))

    def solve(self, pairs: NDArray, weights: NDArray, d_ab: NDArray, d_ba: NDArray, n_nodes: int) -> NDArray:
        """Node positions (N, 3) from the targets of ``v_b - v_a`` (P, 3) and ``v_a - v_b``."""
        a, b = pairs[:, 0], pairs[:, 1]
        w = weights[:, None]
        g = w * (d_ab - d_ba)  # both ordered equations push b - a towards their targets
        rhs = np.zeros((n_nodes, 3))
        for k in range(3):
            rhs[:, k] = np.bincount(b, g[:, k], minlength=n_nodes) - np.bincount(a, g[:, k], minlength=n_nodes)
        n_cls = int(self.node_class.max()) + 1
        rhs_cls = np.zeros((n_cls, 3))
        for k in range(3):
            rhs_cls[:, k] = np.bincount(self.node_class, rhs[:, k], minlength=n_cls)
        y = np.zeros((n_cls, 3))
        y[self.fixed] = self.fixed_values
        rhs_free = np.ascontiguousarray(rhs_cls[self.free] - self.coupling @ self.fixed_values)
        y[self.free] = self.scale * self.factor.solve(rhs_free)
        return y[self.node_class]


# ---------------------------------------------------------- local folding
@dataclass(frozen=True, eq=False)
class GlobalFold:
    """The result of global folding.

    Attributes:
        node_positions: (N, 3).
        frames: (N, 3, 3) rotations ``C_a`` (columns: the node's axes).
        vertex_positions: (V, 3), the mean of each vertex's nodes.
        cg_iterations: conjugate-gradient iterations of the frame solve.
        frame_method: see :class:`FrameSolution`.
        factor: the frame matrix's LU, if any, for preconditioning a re-solve.
        least_squares_frames: (N, 3, 3) the frames before projection, to
            start a re-solve from.
    """

    node_positions: NDArray[np.float64]
    frames: NDArray[np.float64]
    vertex_positions: NDArray[np.float64]
    cg_iterations: int
    frame_method: str = "cg"
    factor: object | None = None
    least_squares_frames: NDArray[np.float64] | None = None


def folded_pairs(graph: FoldingGraph, theta: NDArray) -> NDArray[np.int64]:
    """Pairs (indices) with a fold at either node: the others have ``Q = I``."""
    a, b = graph.pairs[:, 0], graph.pairs[:, 1]
    return np.flatnonzero((theta[a] != 0) | (theta[b] != 0))


def pair_rotations(graph: FoldingGraph, alpha: NDArray, theta: NDArray) -> NDArray[np.float64]:
    """``Q_ab`` (P, 3, 3): the rotation taking b's local fold of the shared wedge onto a's."""
    Q = np.broadcast_to(np.eye(3), (len(graph.pairs), 3, 3)).copy()
    idx = folded_pairs(graph, theta)
    if len(idx):
        Q[idx] = pair_rotations_of(graph, alpha, theta, idx)
    return Q


def pair_rotations_of(graph: FoldingGraph, alpha: NDArray, theta: NDArray, idx: NDArray) -> NDArray[np.float64]:
    """``Q_ab`` (K, 3, 3) of the pairs ``idx`` (K,) only."""
    a, b = graph.pairs[idx, 0], graph.pairs[idx, 1]
    return pair_rotations_between(graph, idx, alpha[a], theta[a], alpha[b], theta[b])


def pair_rotations_between(
    graph: FoldingGraph, idx: NDArray, alpha_a: NDArray, theta_a: NDArray, alpha_b: NDArray, theta_b: NDArray
) -> NDArray[np.float64]:
    """``Q_ab`` (K, 3, 3) of the pairs ``idx`` (K,) for given folds (K,) at their two nodes (radians).

    ``idx`` may repeat a pair, with different folds (several fields at once).
    Computed :data:`BATCH` pairs at a time.
    """
    out = np.empty((len(idx), 3, 3))
    for start in range(0, len(idx), BATCH):
        sl = slice(start, start + BATCH)
        out[sl] = _pair_rotations_batch(graph, idx[sl], alpha_a[sl], theta_a[sl], alpha_b[sl], theta_b[sl])
    return out


def _pair_rotations_batch(
    graph: FoldingGraph, idx: NDArray, alpha_a: NDArray, theta_a: NDArray, alpha_b: NDArray, theta_b: NDArray
) -> NDArray[np.float64]:
    points, area = graph.pair_wedges
    pts, area = points[idx], area[idx]  # (K, 6, 2), (K, 2)
    centre_a = graph.node_points[graph.pairs[idx, 0]][:, None, :]
    centre_b = graph.node_points[graph.pairs[idx, 1]][:, None, :]
    xa = fold_points(pts, centre_a, alpha_a[:, None], theta_a[:, None])
    xb = fold_points(pts, centre_b, alpha_b[:, None], theta_b[:, None])
    w = np.repeat(area / 3.0, 3, axis=1)
    na, nb = _normals(xa.reshape(-1, 2, 3, 3)), _normals(xb.reshape(-1, 2, 3, 3))
    return matching_rotations(xa, xb, w, na, nb, area**2)


def batched_nearest_rotations(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`~fabkit.softfold.rotations.nearest_rotations` of (B, 3, 3), :data:`BATCH` at a time."""
    out = np.empty_like(m)
    for start in range(0, len(m), BATCH):
        out[start : start + BATCH] = nearest_rotations(m[start : start + BATCH])
    return out


def _normals(tri: NDArray) -> NDArray:
    """Unit normals (..., 3) of triangles (..., 3, 3)."""
    u = tri[..., 1, :] - tri[..., 0, :]
    v = tri[..., 2, :] - tri[..., 0, :]
    n = np.empty(u.shape)
    n[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    n[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    n[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return n / np.maximum(np.sqrt(np.einsum("...i,...i->...", n, n)), 1e-300)[..., None]


def _propagated_frames(graph: FoldingGraph, Q: NDArray) -> NDArray[np.float64]:
    """Frames (N, 3, 3) composed along the breadth-first tree from the anchor."""
    frames = np.empty((graph.num_nodes, 3, 3))
    frames[graph.anchor] = np.eye(3)
    a = graph.pairs[:, 0]
    for nodes, parents, pair in graph.bfs_levels:
        rel = Q[pair]
        forward = a[pair] == parents  # pair stored (parent, node): C_node = C_parent Q
        rel = np.where(forward[:, None, None], rel, np.transpose(rel, (0, 2, 1)))
        frames[nodes] = frames[parents] @ rel
    return frames


@dataclass(frozen=True, eq=False)
class _FrameStructure:
    """Where the entries of the frame normal matrix ``H`` (3N x 3N, 3x3 blocks) go, fixed per graph.

    Entries come from three sources, in this order (:meth:`values`): the
    diagonal blocks (one per node, ``sum w I``), the blocks ``(a, b) = -w
    Q`` and ``(b, a) = -w Q^T`` of every pair. ``rows``/``cols`` place them
    in ``H``; ``ff`` selects those between free unknowns (all but the
    anchor's three), which ``ff_rows``/``ff_cols`` place in ``H_ff`` in the
    direct solver's fixed fill-reducing order; ``fa`` those coupling a free
    row (``fa_rows``, in that order) to the anchor's column ``fa_cols``
    (0..2). Matrices are assembled from these coordinates by scipy's
    linear-time conversion, so nothing is sorted per mesh.
    """

    n: int
    rows: NDArray[np.int64]
    cols: NDArray[np.int64]
    diagonal: NDArray[np.float64]  # (N,) sum of weights per node
    ff: NDArray[np.int64]
    ff_rows: NDArray[np.int64]
    ff_cols: NDArray[np.int64]
    fa: NDArray[np.int64]
    fa_rows: NDArray[np.int64]
    fa_cols: NDArray[np.int64]
    inverse: NDArray[np.int64]  # (3N - 3,) the free unknown at each position of the order

    @classmethod
    def build(cls, graph: "FoldingGraph", node_order: NDArray[np.int64]) -> "_FrameStructure":
        """``node_order`` (:attr:`FoldingGraph.frame_order`): each free node's position in the order."""
        n = graph.num_nodes
        a, b = graph.pairs[:, 0], graph.pairs[:, 1]
        block_rows, block_cols = np.r_[np.arange(n), a, b], np.r_[np.arange(n), b, a]
        r, c = np.divmod(np.arange(9), 3)
        rows = (3 * block_rows[:, None] + r).ravel()
        cols = (3 * block_cols[:, None] + c).ravel()
        position = np.full(n, -1, dtype=np.int64)  # of each node in the order; the anchor has none
        position[np.arange(n) != graph.anchor] = node_order
        pr, pc = position[block_rows], position[block_cols]
        ff = np.flatnonzero(np.repeat((pr >= 0) & (pc >= 0), 9))
        fa = np.flatnonzero(np.repeat((pr >= 0) & (pc < 0), 9))
        ordered_rows = (3 * pr[:, None] + r).ravel()
        ordered_cols = (3 * pc[:, None] + c).ravel()
        node_inverse = np.argsort(node_order)
        inverse = (3 * node_inverse[:, None] + np.arange(3)).ravel()
        diagonal = np.bincount(a, graph.pair_weights, minlength=n) + np.bincount(b, graph.pair_weights, minlength=n)
        return cls(
            n, rows, cols, diagonal, ff, ordered_rows[ff], ordered_cols[ff],
            fa, ordered_rows[fa], np.tile(c, len(block_rows))[fa], inverse,
        )

    def values(self, graph: "FoldingGraph", Q: NDArray) -> NDArray[np.float64]:
        """Entries of ``H`` (in the order of ``rows``/``cols``) for the pair rotations ``Q`` (P, 3, 3)."""
        w = graph.pair_weights[:, None, None]
        diag = self.diagonal[:, None, None] * np.eye(3)[None]
        return np.concatenate([diag.ravel(), (-w * Q).ravel(), (-w * np.transpose(Q, (0, 2, 1))).ravel()])

    def matrix(self, data: NDArray) -> sp.csr_matrix:
        """``H`` (3N x 3N) in the nodes' own order."""
        m = 3 * self.n
        return sp.csr_matrix((data, (self.rows, self.cols)), shape=(m, m))

    def ordered_system(self, data: NDArray) -> tuple[sp.csc_matrix, NDArray[np.float64]]:
        """``H_ff`` in the fill-reducing order (CSC) and its right-hand sides (3N - 3, 3).

        The anchor's frame is the identity, so column ``j`` of the right-hand
        side is minus ``H``'s column ``3 anchor + j`` on the free rows.
        """
        m = len(self.inverse)
        H = sp.csc_matrix((data[self.ff], (self.ff_rows, self.ff_cols)), shape=(m, m))
        vals = -data[self.fa]
        rhs = np.zeros((m, 3))
        for j in range(3):
            sel = self.fa_cols == j
            rhs[:, j] = np.bincount(self.fa_rows[sel], vals[sel], minlength=m)
        return H, rhs


def _small_against_frames(error: NDArray, frames: NDArray, tolerance: float) -> bool:
    """True if each node's block of ``error`` is below ``tolerance`` times its frame's scale.

    Both hold one 3x3 block per node (``(n, 3, 3)``, or ``(3n, 3)`` stacked).
    Least-squares frames shrink far from the anchor on curved fields, and the
    projection to a rotation amplifies an error by the block's smallest
    singular value (:func:`fabkit.softfold.multilevel.node_scale`), so an
    absolute test would not bound the projected frames.
    """
    blocks = np.abs(error).reshape(-1, 9).max(axis=1)
    return bool((blocks <= tolerance * multilevel.node_scale(frames.reshape(-1, 3))).all())


def _solve_frames_pcg(
    graph: FoldingGraph, Q: NDArray, initial: NDArray | None = None, max_iterations: int = CG_MAX_ITERATIONS
) -> tuple[NDArray | None, int]:
    """Frames by preconditioned conjugate gradients (see the module docstring).

    The preconditioner ``T^T (L^-1 x I) T`` uses a frame field ``T``: first
    the breadth-first tree's (or ``initial``, e.g. the frames of the previous
    fold), then, once the residual has dropped by :data:`CG_RESTART`, the
    current solution's (the tree puts every loop's inconsistency on a few
    edges; the least-squares frames spread it). Returns ``(None, n)`` if not
    converged within ``max_iterations``.
    """
    structure = graph.frame_structure
    H = structure.matrix(structure.values(graph, Q))
    free, lap = graph.frame_laplacian
    n = graph.num_nodes
    mask = np.ones(n, dtype=bool)
    mask[graph.anchor] = False

    def apply(X: NDArray) -> NDArray:
        out = (H @ X.reshape(3 * n, 3)).reshape(n, 3, 3)
        out[~mask] = 0.0
        return out

    def make_preconditioner(frames: NDArray):
        framesT = np.transpose(frames, (0, 2, 1))

        def precondition(r: NDArray) -> NDArray:
            y = (frames @ r).reshape(n, 9)
            z = np.zeros_like(y)
            z[free] = lap.solve(y[free])
            z = framesT @ z.reshape(n, 3, 3)
            z[~mask] = 0.0
            return z

        return precondition

    tree = _propagated_frames(graph, Q) if initial is None else nearest_rotations(initial)
    X = np.transpose(tree, (0, 2, 1)).copy()  # blocks hold C^T
    total = 0
    for stage, tolerance in enumerate((CG_RESTART, CG_TOLERANCE)):
        frames = tree if stage == 0 else nearest_rotations(np.transpose(X, (0, 2, 1)))
        converged = False
        precondition = make_preconditioner(frames)
        R = -apply(X)
        Z = precondition(R)
        if _small_against_frames(Z, X, tolerance):
            continue
        Pd = Z.copy()
        rz = np.einsum("nij,nij->j", R, Z)  # one CG per column (3 independent right-hand sides)
        while total < max_iterations:
            total += 1
            HP = apply(Pd)
            step = rz / np.maximum(np.einsum("nij,nij->j", Pd, HP), 1e-300)
            X += step[None, None, :] * Pd
            R -= step[None, None, :] * HP
            Z = precondition(R)
            if _small_against_frames(Z, X, tolerance):
                converged = True
                break
            rz_new = np.einsum("nij,nij->j", R, Z)
            Pd = Z + (rz_new / np.maximum(rz, 1e-300))[None, None, :] * Pd
            rz = rz_new
        if not converged:
            return None, total
    return np.transpose(X, (0, 2, 1)), total


def _frame_system(graph: FoldingGraph, Q: NDArray) -> tuple[sp.csc_matrix, NDArray, NDArray]:
    """``H_ff`` in the fixed fill-reducing order (CSC), its right-hand sides (m, 3), the order."""
    structure = graph.frame_structure
    H, rhs = structure.ordered_system(structure.values(graph, Q))
    return H, rhs, structure.inverse


def _frames_from(graph: FoldingGraph, y: NDArray, inverse: NDArray) -> NDArray:
    """Frames (N, 3, 3) from the permuted free unknowns (m, 3)."""
    n = graph.num_nodes
    X = np.zeros((3 * n, 3))
    fixed = 3 * graph.anchor + np.arange(3)
    X[fixed] = np.eye(3)
    x = np.empty_like(y)
    x[inverse] = y
    X[_free_unknowns(graph)] = x
    return np.transpose(X.reshape(n, 3, 3), (0, 2, 1))


def _unknowns_of(graph: FoldingGraph, frames: NDArray, inverse: NDArray) -> NDArray:
    """The permuted free unknowns (m, 3) of frames (N, 3, 3): the inverse of :func:`_frames_from`."""
    n = graph.num_nodes
    X = np.transpose(frames, (0, 2, 1)).reshape(3 * n, 3)
    return X[_free_unknowns(graph)][inverse]


def _free_unknowns(graph: FoldingGraph) -> NDArray[np.int64]:
    """Indices (3N - 3,) of the frame unknowns other than the anchor's three."""
    return np.delete(np.arange(3 * graph.num_nodes), 3 * graph.anchor + np.arange(3))


def _solve_frames_direct(graph: FoldingGraph, Q: NDArray) -> tuple[NDArray, object]:
    """Frames by a sparse LU of the normal matrix (new numbers, the mesh's fixed order), and the LU."""
    H, rhs, inverse = _frame_system(graph, Q)
    lu = splu(H, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return _frames_from(graph, lu.solve(rhs), inverse), lu


def _solve_frames_refined(
    graph: FoldingGraph, Q: NDArray, factor, initial: NDArray, max_iterations: int
) -> tuple[NDArray | None, int]:
    """Conjugate gradients on ``H_ff``, preconditioned by the LU of an earlier ``H_ff``.

    After a small change of the fold field the earlier factorization is a
    close approximation of the new matrix, defects and all, so a few
    iterations (each two triangular solves) replace a factorization.
    Returns ``(None, n)`` if not converged in ``max_iterations``.
    """
    H, rhs, inverse = _frame_system(graph, Q)
    x = _unknowns_of(graph, initial, inverse)
    r = rhs - H @ x
    z = factor.solve(r)
    if _small_against_frames(z, x, CG_TOLERANCE):
        return _frames_from(graph, x, inverse), 0
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    for it in range(1, max_iterations + 1):
        Hp = H @ p
        step = rz / np.maximum(np.einsum("ij,ij->j", p, Hp), 1e-300)
        x += step * p
        r -= step * Hp
        z = factor.solve(r)
        if _small_against_frames(z, x, CG_TOLERANCE):
            return _frames_from(graph, x, inverse), it
        rz_new = np.einsum("ij,ij->j", r, z)
        p = z + (rz_new / np.maximum(rz, 1e-300)) * p
        rz = rz_new
    return None, max_iterations


def _frame_blocks(graph: FoldingGraph, Q: NDArray) -> tuple[NDArray, NDArray]:
    """Off-diagonal blocks ``-w Q`` (P, 3, 3) of the frame matrix with the anchor decoupled, and
    the right-hand sides (3N, 3) of frames stacked as ``C^T`` blocks, anchor block ``d I``.

    Decoupling the anchor (its pairs' blocks zero, their ``C_anchor = I`` terms
    moved to the right-hand side) keeps the matrix symmetric and leaves the
    anchor's row ``d C^T = d I``: the solution holds it exactly.
    """
    a, b = graph.pairs[:, 0], graph.pairs[:, 1]
    w = graph.pair_weights
    off = -w[:, None, None] * Q
    rhs = np.zeros((graph.num_nodes, 3, 3))
    at = np.flatnonzero((a == graph.anchor) | (b == graph.anchor))
    first = a[at] == graph.anchor  # pair (anchor, b): row b gets -H_b,anchor = w Q^T
    rhs[np.where(first, b[at], a[at])] = w[at, None, None] * np.where(
        first[:, None, None], np.transpose(Q[at], (0, 2, 1)), Q[at]
    )
    rhs[graph.anchor] = graph.node_weights[graph.anchor] * np.eye(3)
    off[at] = 0.0
    return off, rhs.reshape(-1, 3)


def _solve_frames_multilevel(
    graph: FoldingGraph, Q: NDArray, initial: NDArray | None = None
) -> tuple[NDArray | None, int]:
    """Frames by multigrid-preconditioned conjugate gradients (:mod:`fabkit.softfold.multilevel`).

    Starts from ``initial`` frames (a re-solve) or from zero frames (the
    least-squares frames shrink away from the anchor where the field is
    curved: zero is closer than any rotation). Returns ``(None, n)`` if not
    converged in :data:`MULTILEVEL_MAX_ITERATIONS`.
    """
    off, rhs = _frame_blocks(graph, Q)
    hierarchy = multilevel.Hierarchy.build(graph.multilevel_structure, graph.node_weights, off, rotations=Q)
    if initial is None:
        x0 = np.zeros_like(rhs)
    else:
        x0 = np.ascontiguousarray(np.transpose(initial, (0, 2, 1))).reshape(-1, 3)
    x0[3 * graph.anchor : 3 * graph.anchor + 3] = np.eye(3)
    with single_threaded_blas():  # dot products of a few 100,000 entries: waking a second thread costs more
        x, iterations = multilevel.solve(hierarchy, rhs, x0, MULTILEVEL_TOLERANCE, MULTILEVEL_MAX_ITERATIONS)
    if x is None:
        return None, iterations
    return np.transpose(x.reshape(-1, 3, 3), (0, 2, 1)), iterations


def _tree_frames_if_exact(graph: FoldingGraph, Q: NDArray) -> NDArray | None:
    """The breadth-first tree's frames if they solve every pair's equation (a developable field), else None.

    A field is developable only if the rotations close around every cycle,
    so a sample of triangles' cycles rejects most curved fields before the
    whole tree is composed.
    """
    if not _sampled_cycles_close(graph, Q):
        return None
    frames = _propagated_frames(graph, Q)
    a, b = graph.pairs[:, 0], graph.pairs[:, 1]
    for start in range(0, len(a), BATCH):
        sl = slice(start, start + BATCH)
        if np.abs(frames[b[sl]] - frames[a[sl]] @ Q[sl]).max(initial=0.0) > TREE_EXACT_TOLERANCE:
            return None
    return frames


def _sampled_cycles_close(graph: FoldingGraph, Q: NDArray) -> bool:
    """Whether ``Q_uv Q_vw Q_wu = I`` around up to :data:`CYCLE_SAMPLE` triangles of whole-vertex nodes."""
    mesh = graph.mesh
    tri = mesh.triangles
    regular = graph.node_own_hint == -2
    whole = np.flatnonzero(regular[tri].all(axis=1))
    if len(whole) == 0:
        return True
    pick = whole[np.linspace(0, len(whole) - 1, min(CYCLE_SAMPLE, len(whole))).astype(np.int64)]
    u, v, w = tri[pick, 0], tri[pick, 1], tri[pick, 2]
    n = graph.num_nodes
    keys = graph.pairs[:, 0] * n + graph.pairs[:, 1]

    def rotation(x: NDArray, y: NDArray) -> NDArray:  # Q_xy with C_y = C_x Q_xy
        p = np.searchsorted(keys, np.minimum(x, y) * n + np.maximum(x, y))
        q = Q[p]
        return np.where((x < y)[:, None, None], q, np.transpose(q, (0, 2, 1)))

    loop = rotation(u, v) @ rotation(v, w) @ rotation(w, u)
    return bool(np.abs(loop - np.eye(3)).max() <= TREE_EXACT_TOLERANCE)


@dataclass(frozen=True, eq=False)
class FrameSolution:
    """Least-squares frames and how they were found.

    Attributes:
        frames: (N, 3, 3), not yet projected to rotations.
        iterations: conjugate-gradient iterations.
        method: ``"tree"`` (the breadth-first frames were exact: a developable
            field), ``"cg"``, ``"refined"`` (CG preconditioned by an earlier
            LU), ``"multilevel"`` (CG preconditioned by multigrid) or
            ``"direct"`` (a new LU).
        factor: the LU of the frame matrix when one was made or used, to
            precondition the next solve.
    """

    frames: NDArray[np.float64]
    iterations: int
    method: str
    factor: object | None


def _check_solver(frame_solver: str) -> None:
    if frame_solver not in FRAME_SOLVERS:
        known = ", ".join(map(repr, FRAME_SOLVERS))
        raise InputError(f"frame_solver must be one of {known}, not {frame_solver!r}")


def solve_frames(
    graph: FoldingGraph,
    Q: NDArray,
    *,
    frame_solver: FrameSolver = "auto",
    initial: NDArray | None = None,
    factor: object | None = None,
) -> FrameSolution:
    """Least-squares frames for pair rotations Q (P, 3, 3).

    ``"direct"`` factors the normal matrix (the mesh's fixed order, new
    numbers); ``"pcg"`` runs CG preconditioned by the graph Laplacian in the
    tree's (or ``initial``) frame field; ``"multilevel"`` runs CG
    preconditioned by aggregation multigrid from ``initial`` frames if given
    (a new LU should it not converge, which has not been seen). ``"auto"``
    (default) takes the tree frames when they are exact (a developable
    field); else, from :data:`MULTILEVEL_MIN_NODES` nodes, ``"multilevel"``;
    below, when an earlier LU ``factor`` and ``initial`` frames are given (a
    re-solve after a change of magnitudes), CG preconditioned by that factor
    for up to :data:`AUTO_REFINE_ITERATIONS` iterations, else a new
    factorization.
    """
    _check_solver(frame_solver)
    graph.bfs_levels  # a sheet in pieces is refused here, whatever the solver
    if frame_solver == "direct":
        frames, lu = _solve_frames_direct(graph, Q)
        return FrameSolution(frames, 0, "direct", lu)
    if frame_solver == "pcg":
        frames, iterations = _solve_frames_pcg(graph, Q, initial)
        if frames is None:
            raise RuntimeError(f"frame solve did not converge in {iterations} conjugate-gradient iterations")
        return FrameSolution(frames, iterations, "cg", None)
    if frame_solver == "auto":
        frames = _tree_frames_if_exact(graph, Q)
        if frames is not None:
            return FrameSolution(frames, 0, "tree", factor)
    if graph.uses_multilevel(frame_solver):
        frames, iterations = _solve_frames_multilevel(graph, Q, initial)
        if frames is not None:
            return FrameSolution(frames, iterations, "multilevel", None)
    elif factor is not None and initial is not None:
        frames, iterations = _solve_frames_refined(graph, Q, factor, initial, AUTO_REFINE_ITERATIONS)
        if frames is not None:
            return FrameSolution(frames, iterations, "refined", factor)
    frames, lu = _solve_frames_direct(graph, Q)
    return FrameSolution(frames, 0, "direct", lu)


def fold_globally(
    graph: FoldingGraph,
    alpha: NDArray[np.float64],
    theta: NDArray[np.float64],
    *,
    frame_solver: FrameSolver = "auto",
    initial_frames: NDArray | None = None,
    factor: object | None = None,
) -> GlobalFold:
    """Assemble the local folds of the node field ``alpha``, ``theta`` (N,) into a folded sheet.

    ``initial_frames`` and ``factor`` (from an earlier :class:`GlobalFold`)
    speed up a re-solve; see :func:`solve_frames`.
    """
    Q = pair_rotations(graph, alpha, theta)
    solution = solve_frames(graph, Q, frame_solver=frame_solver, initial=initial_frames, factor=factor)
    frames, iterations, method = solution.frames, solution.iterations, solution.method
    raw = frames
    frames = batched_nearest_rotations(frames)
    a, b = graph.pairs[:, 0], graph.pairs[:, 1]
    centres = graph.node_points
    d_ab = np.empty((len(a), 3))
    d_ba = np.empty((len(a), 3))
    for start in range(0, len(a), BATCH):
        sl = slice(start, start + BATCH)
        pa, pb = a[sl], b[sl]
        flat_a = np.column_stack([centres[pa], np.zeros(len(pa))])
        flat_b = np.column_stack([centres[pb], np.zeros(len(pb))])
        c_ab = fold_points(centres[pb], centres[pa], alpha[pa], theta[pa]) - flat_a  # b seen from a
        c_ba = fold_points(centres[pa], centres[pb], alpha[pb], theta[pb]) - flat_b  # a seen from b
        d_ab[sl] = np.einsum("pij,pj->pi", frames[pa], c_ab)
        d_ba[sl] = np.einsum("pij,pj->pi", frames[pb], c_ba)
    nodes = graph.position_system.solve(graph.pairs, graph.pair_weights, d_ab, d_ba, graph.num_nodes)
    V = graph.mesh.num_vertices
    count = np.bincount(graph.node_vertex, minlength=V).astype(np.float64)
    vertex = np.column_stack([np.bincount(graph.node_vertex, nodes[:, k], minlength=V) for k in range(3)])
    return GlobalFold(nodes, frames, vertex / count[:, None], iterations, method, solution.factor, raw)
