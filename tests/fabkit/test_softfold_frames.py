"""The frame solve of global folding: aggregation multigrid against least squares and the direct solve.

The frames minimise ``sum_p w_p |C_b - C_a Q_ab|^2`` with the anchor's frame
fixed to the identity (Sec. 4.2 of Zhu, Igarashi, Mitani, *Soft Folding*).
References here are that least-squares problem solved densely from its
equations, closed forms for flat connections (``Q_ab = G_a^T G_b``: the
frames are ``G_anchor^T G_i``), and the sparse LU of the normal matrix.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from fabkit.errors import InputError
from fabkit.softfold import FoldHint, FoldMap, SoftFolder
from fabkit.softfold import globalfold as gf
from fabkit.softfold import multilevel as ml

SEEDS = st.integers(0, 2**31 - 1)


# ----------------------------------------------------------------- helpers
def grid_pairs(rows: int, cols: int) -> np.ndarray:
    """Pairs (a < b) of a triangulated grid: right, down and down-right neighbours."""
    ij = np.arange(rows * cols).reshape(rows, cols)
    pairs = np.r_[
        np.c_[ij[:, :-1].ravel(), ij[:, 1:].ravel()],
        np.c_[ij[:-1].ravel(), ij[1:].ravel()],
        np.c_[ij[:-1, :-1].ravel(), ij[1:, 1:].ravel()],
    ]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def flat_rotations(pairs: np.ndarray, G: np.ndarray) -> np.ndarray:
    """``Q_ab = G_a^T G_b``: a connection without curvature."""
    return np.transpose(G[pairs[:, 0]], (0, 2, 1)) @ G[pairs[:, 1]]


def curved_rotations(pairs: np.ndarray, n: int, twist: float, seed: int) -> np.ndarray:
    """A smooth frame field times a random rotation of up to ``twist`` radians on every pair."""
    rng = np.random.default_rng(seed)
    G = Rotation.from_rotvec(0.3 * rng.standard_normal((n, 3))).as_matrix()
    noise = Rotation.from_rotvec(twist * rng.uniform(-1, 1, (len(pairs), 3))).as_matrix()
    return np.transpose(G[pairs[:, 0]], (0, 2, 1)) @ noise @ G[pairs[:, 1]]


def system(pairs: np.ndarray, weights: np.ndarray, Q: np.ndarray, n: int, anchor: int):
    graph = SimpleNamespace(pairs=pairs, pair_weights=weights, num_nodes=n, anchor=anchor)
    graph.node_weights = np.bincount(pairs[:, 0], weights, minlength=n) + np.bincount(
        pairs[:, 1], weights, minlength=n
    )
    off, rhs = gf._frame_blocks(graph, Q)
    return graph.node_weights, off, rhs


def least_squares_frames(
    pairs: np.ndarray, weights: np.ndarray, Q: np.ndarray, n: int, anchor: int
) -> np.ndarray:
    """Frames (n, 3, 3) from the equations ``sqrt(w) (C_b - C_a Q_ab) = 0``, densely: ``C^T`` rows stacked."""
    # in X = C^T: X_b - Q^T X_a = 0, one 3-row block per pair
    P = len(pairs)
    E = np.zeros((3 * P, 3 * n))
    s = np.sqrt(weights)
    for k in range(3):
        E[3 * np.arange(P) + k, 3 * pairs[:, 1] + k] = s
    for i in range(3):
        for j in range(3):
            E[3 * np.arange(P) + i, 3 * pairs[:, 0] + j] = -s * Q[:, j, i]
    fixed = 3 * anchor + np.arange(3)
    free = np.setdiff1d(np.arange(3 * n), fixed)
    X = np.zeros((3 * n, 3))
    X[fixed] = np.eye(3)
    X[free] = np.linalg.lstsq(E[:, free], -E[:, fixed] @ np.eye(3), rcond=None)[0]
    return np.transpose(X.reshape(n, 3, 3), (0, 2, 1))


def multigrid_frames(pairs, weights, Q, n, anchor, coarsest=40, tolerance=1e-9):
    structure = ml.MultilevelStructure.build(pairs, weights, n, [anchor], coarsest_nodes=coarsest)
    d, off, rhs = system(pairs, weights, Q, n, anchor)
    hierarchy = ml.Hierarchy.build(structure, d, off, rotations=Q)
    x0 = np.zeros_like(rhs)
    x0[3 * anchor : 3 * anchor + 3] = np.eye(3)
    x, iterations = ml.solve(hierarchy, rhs, x0, tolerance, 200)
    assert x is not None
    return np.transpose(x.reshape(n, 3, 3), (0, 2, 1)), iterations, structure, hierarchy


def dense(matrix) -> np.ndarray:
    return matrix.toarray() if sp.issparse(matrix) else np.asarray(matrix)


def finest_operator(hierarchy) -> np.ndarray:
    ops = hierarchy.levels[0]
    return dense(ops.A) + (np.diag(ops.diagonal[:, 0]) if ops.diagonal is not None else 0.0)


# --------------------------------------------------------------- structure
class TestAggregation:
    def test_independent_set_is_maximal_with_roots_three_edges_apart(self):
        pairs = grid_pairs(23, 19)
        n = 23 * 19
        indptr, neighbour, _, _ = ml._closed_neighbourhoods(pairs, n)
        roots = ml.independent_set(indptr, neighbour, np.random.default_rng(1).permutation(n), 2)
        adjacency = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        reach = sp.eye(n) + adjacency + adjacency.T
        within2 = (reach @ reach).toarray() > 0
        sub = within2[np.ix_(roots, roots)]
        assert np.array_equal(sub, np.eye(len(roots), dtype=bool))  # no two roots within two edges
        assert within2[roots].any(axis=0).all()  # every node within two edges of a root

    def test_aggregates_are_trees_of_depth_two_and_the_fixed_node_is_alone(self):
        pairs = grid_pairs(30, 30)
        n, anchor = 900, 465
        agg = ml.Aggregation.build(pairs, np.ones(len(pairs)), n, np.array([anchor]))
        sizes = np.bincount(agg.aggregate)
        assert sizes[agg.aggregate[anchor]] == 1
        assert 5 <= np.median(sizes) <= 19  # a root, its 1-ring and part of its 2-ring
        depth = np.zeros(n, dtype=int)
        for level, (nodes, parents, via) in enumerate(agg.tree, start=1):
            assert np.array_equal(agg.aggregate[nodes], agg.aggregate[parents])
            assert np.array_equal(np.sort(pairs[via], axis=1), np.sort(np.c_[nodes, parents], axis=1))
            depth[nodes] = level
        assert (depth <= 2).all()
        assert len(np.unique(agg.aggregate[depth == 0])) == agg.num_aggregates  # one root each
        # coarse pairs: exactly the aggregates joined by some pair
        A, B = agg.aggregate[pairs[:, 0]], agg.aggregate[pairs[:, 1]]
        cross = {(min(x, y), max(x, y)) for x, y in zip(A, B) if x != y}
        assert cross == set(map(tuple, agg.coarse_pairs))

    @settings(max_examples=25, deadline=None)
    @given(SEEDS)
    def test_block_layout_assembles_the_blocks(self, seed):
        rng = np.random.default_rng(seed)
        n_rows, n_cols = int(rng.integers(1, 6)), int(rng.integers(1, 6))
        cells = rng.permutation(n_rows * n_cols)[: int(rng.integers(1, n_rows * n_cols + 1))]
        rows, cols = cells // n_cols, cells % n_cols
        blocks = rng.standard_normal((4, 3, 3))
        source = rng.integers(0, 4, len(cells))
        transposed = rng.random(len(cells)) < 0.5
        order, indptr, indices = ml._block_layout(rows, cols, source, transposed, n_rows, n_cols)
        got = sp.csr_matrix((blocks.ravel()[order], indices, indptr), shape=(3 * n_rows, 3 * n_cols))
        want = np.zeros((3 * n_rows, 3 * n_cols))
        for r, c, s, t in zip(rows, cols, source, transposed):
            want[3 * r : 3 * r + 3, 3 * c : 3 * c + 3] = blocks[s].T if t else blocks[s]
        assert np.array_equal(got.toarray(), want)
        assert got.has_sorted_indices


class TestHierarchy:
    def test_galerkin_operators_and_orthogonal_prolongators(self):
        pairs = grid_pairs(24, 24)
        n = 576
        Q = curved_rotations(pairs, n, 0.2, seed=3)
        _, _, structure, h = multigrid_frames(pairs, np.ones(len(pairs)), Q, n, 300, coarsest=20)
        assert len(structure.levels) >= 3
        A = finest_operator(h)
        for k in range(len(h.levels) - 1):
            P = dense(h.levels[k].P)
            sizes = np.bincount(structure.levels[k].aggregation.aggregate)
            assert np.allclose(P.T @ P, np.diag(np.repeat(sizes, 3)), atol=1e-12)  # frames are rotations
            assert np.allclose(dense(h.levels[k].AP), A @ P, atol=1e-12)
            A = P.T @ A @ P
            assert np.allclose(dense(h.levels[k + 1].A), A, atol=1e-11)

    @settings(max_examples=15, deadline=None)
    @given(SEEDS, st.floats(0.0, 1.5))
    def test_every_cycle_returns_the_product_of_its_result(self, seed, twist):
        pairs = grid_pairs(20, 17)
        n = 340
        Q = curved_rotations(pairs, n, twist, seed)
        structure = ml.MultilevelStructure.build(pairs, np.ones(len(pairs)), n, [7], coarsest_nodes=10)
        d, off, _ = system(pairs, np.ones(len(pairs)), Q, n, 7)
        h = ml.Hierarchy.build(structure, d, off, rotations=Q)
        A = finest_operator(h)
        r = np.random.default_rng(seed).standard_normal((3 * n, 3))
        z, Az = h.cycle(0, r)
        assert np.abs(A @ z - Az).max() <= 1e-12 * np.abs(Az).max()
        z1, Az1 = h.cycle(1, r[: h.levels[1].A.shape[0]])
        assert np.abs(dense(h.levels[1].A) @ z1 - Az1).max() <= 1e-12 * np.abs(Az1).max()

    @settings(max_examples=40, deadline=None)
    @given(SEEDS)
    def test_node_scale_bounds_the_smallest_singular_value(self, seed):
        rng = np.random.default_rng(seed)
        X = rng.standard_normal((50, 3, 3)) * rng.uniform(1e-3, 1e3, (50, 1, 1))
        smallest = np.linalg.svd(X, compute_uv=False)[:, -1]
        assert (ml.node_scale(X.reshape(-1, 3)) <= smallest * (1 + 1e-12)).all()


# ---------------------------------------------------------------- solution
class TestMultigridFrames:
    def test_flat_connection_gives_the_gauge_frames(self):
        pairs = grid_pairs(25, 21)
        n, anchor = 525, 260
        G = Rotation.random(n, random_state=5).as_matrix()
        C, _, _, _ = multigrid_frames(pairs, np.ones(len(pairs)), flat_rotations(pairs, G), n, anchor)
        assert np.abs(C - np.transpose(G[anchor]) @ G).max() < 1e-9  # C_b = C_a G_a^T G_b, C_anchor = I
        same = np.broadcast_to(Rotation.from_rotvec([0.3, -1.0, 0.4]).as_matrix(), (n, 3, 3))
        C, _, _, _ = multigrid_frames(pairs, np.ones(len(pairs)), flat_rotations(pairs, same), n, anchor)
        assert np.abs(C - np.eye(3)).max() < 1e-9  # one rotation everywhere: Q = I, all frames the identity

    @settings(max_examples=8, deadline=None)
    @given(SEEDS, st.floats(0.05, 2.0))
    def test_curved_connection_matches_least_squares(self, seed, twist):
        pairs = grid_pairs(16, 13)
        n = 208
        rng = np.random.default_rng(seed)
        weights = rng.uniform(0.5, 2.0, len(pairs))
        anchor = int(rng.integers(n))
        Q = curved_rotations(pairs, n, twist, seed)
        C, _, _, _ = multigrid_frames(pairs, weights, Q, n, anchor, coarsest=12)
        ref = least_squares_frames(pairs, weights, Q, n, anchor)
        # frames shrink away from the anchor as the twist grows (by 1e-12 at 2 radians): relative
        # agreement where the dense reference itself resolves them (1e-4 of the largest and up)
        scale = np.linalg.svd(ref, compute_uv=False)[:, -1]
        resolved = scale >= ml.SCALE_FLOOR
        assert resolved.sum() >= 20
        assert (np.abs(C - ref).max(axis=(1, 2)) <= 1e-8 * np.maximum(scale, ml.SCALE_FLOOR)).all()
        projected = gf.batched_nearest_rotations(C) - gf.batched_nearest_rotations(ref)
        projected = np.abs(projected).max(axis=(1, 2))
        assert projected[resolved].max() < 1e-8


# ------------------------------------------------------------ soft folding
RECT = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
HOLE = np.array([[1.3, 0.35], [1.3, 0.6], [1.6, 0.6], [1.6, 0.35]])


def crossing_map(resolution: float) -> FoldMap:
    """Two soft hints crossing a sharp one, and a hole: curved, split vertices, an inner boundary."""
    folds = (
        FoldHint([[0.2, 0.0], [1.2, 1.0]], 1.2, 0.4),
        FoldHint([[0.2, 1.0], [1.2, 0.0]], -0.9, 0.4),
        FoldHint([[0.9, 0.0], [0.9, 1.0]], 0.8, 1.0),
    )
    return FoldMap(RECT, holes=(HOLE,), folds=folds, resolution=resolution, max_width=0.3)


@pytest.fixture
def small_levels(monkeypatch):
    """Multigrid from any size, with levels down to 60 nodes (several levels on small meshes)."""
    monkeypatch.setattr(ml, "COARSEST_NODES", 60)
    monkeypatch.setattr(gf, "MULTILEVEL_MIN_NODES", 0)


class TestGlobalFolding:
    def test_multilevel_matches_direct_with_crossing_hints_and_a_hole(self, small_levels):
        fm = crossing_map(0.045)
        direct = SoftFolder(fm, frame_solver="direct")
        multi = SoftFolder(fm, frame_solver="multilevel")
        assert multi.graph.split_vertices.size >= 2 and len(multi.graph.multilevel_structure.levels) >= 3
        a, b = direct.fold(), multi.fold()
        assert multi._last.frame_method == "multilevel" and direct._last.frame_method == "direct"
        assert np.abs(multi._last.frames - direct._last.frames).max() < 1e-8
        size = 2.0
        assert np.abs(a.state.vertices_coords - b.state.vertices_coords).max() < 1e-7 * size
        # the hole stays open and the soft folds bend the sheet: not a trivial agreement
        assert np.ptp(a.state.vertices_coords[:, 2]) > 0.1

    def test_resolve_starts_from_the_last_frames_and_matches_a_fresh_solve(self, small_levels):
        fm = crossing_map(0.05)
        folder = SoftFolder(fm)  # "auto": multigrid at every size here
        first = folder.fold()
        assert folder._last.frame_method == "multilevel"
        cold = first.stats["cg_iterations"]
        again = folder.fold(magnitudes=[1.15, -0.85, 0.8])
        assert folder._last.frame_method == "multilevel" and again.stats["cg_iterations"] <= cold
        fresh = SoftFolder(fm.with_folds([1.15, -0.85, 0.8]), frame_solver="direct").fold()
        assert np.abs(again.state.vertices_coords - fresh.state.vertices_coords).max() < 2e-7

    def test_iterations_do_not_grow_with_refinement(self, small_levels, monkeypatch):
        monkeypatch.setattr(ml, "COARSEST_NODES", 30)
        counts, levels, nodes = [], [], []
        for h in (0.05, 0.035, 0.025):  # about 1,000, 2,000 and 4,000 nodes
            folder = SoftFolder(crossing_map(h), frame_solver="multilevel")
            counts.append(folder.fold().stats["cg_iterations"])
            levels.append(len(folder.graph.multilevel_structure.levels))
            nodes.append(folder.graph.num_nodes)
        assert nodes[2] > 3.5 * nodes[0] and levels[2] > levels[0]
        assert max(counts) <= 30 and max(counts) - min(counts) <= 4, counts

    def test_developable_field_takes_the_tree_frames(self):
        fm = FoldMap(RECT, folds=(FoldHint([[0.8, 0.0], [1.1, 1.0]], 1.4, 1.0),), resolution=0.08)
        folder = SoftFolder(fm)
        alpha, theta = folder.node_field(np.array([1.4]), [1.0])
        Q = gf.pair_rotations(folder.graph, alpha, theta)
        solution = gf.solve_frames(folder.graph, Q)
        assert solution.method == "tree"
        direct = gf.solve_frames(folder.graph, Q, frame_solver="direct")
        assert np.abs(solution.frames - direct.frames).max() < 1e-9
        curved = SoftFolder(crossing_map(0.08))
        magnitudes = np.array([f.magnitude for f in curved.fold_map.folds])
        alpha, theta = curved.node_field(magnitudes, [0.4, 0.4, 1.0])
        assert gf._tree_frames_if_exact(curved.graph, gf.pair_rotations(curved.graph, alpha, theta)) is None

    def test_auto_keeps_the_direct_solve_on_small_meshes(self):
        folder = SoftFolder(crossing_map(0.08))
        assert folder.graph.num_nodes < gf.MULTILEVEL_MIN_NODES
        folder.fold()
        assert folder._last.frame_method == "direct"

    def test_unknown_frame_solver_is_refused(self):
        folder = SoftFolder(crossing_map(0.1))
        Q = np.broadcast_to(np.eye(3), (len(folder.graph.pairs), 3, 3))
        with pytest.raises(InputError, match="multilevel"):
            gf.solve_frames(folder.graph, Q, frame_solver="amg")
