"""Aggregation multigrid for 3x3-block connection Laplacians: the frame system of global folding.

The frame system of :mod:`fabkit.softfold.globalfold` has one 3x3 block row
per node: ``d I`` on the diagonal (``d`` the sum of the node's pair weights)
and ``-w Q_ab`` (a rotation) between neighbours; three right-hand sides; new
numbers for every fold field on a fixed graph. Its near-null space is locally
the parallel transport of a frame along the rotations, not the constants of a
scalar Laplacian, and no global frame field fits it where the field is
curved (the transport around a loop does not close). So the coarse spaces
here are built from *local* frames:

- once per graph (:class:`MultilevelStructure`): aggregates of about ten nodes
  (a distance-2 maximal independent set and its two-rings, found by vectorised
  max-propagation as in Bell, Dalton & Olson 2012), a spanning tree of depth
  at most two inside each aggregate, the coarse graph; recursively down to
  :data:`COARSEST_NODES` nodes. Also the fixed index maps of every product
  below.
- per fold (:class:`Hierarchy`): each node's frame relative to its aggregate's
  root, composed along the aggregate's tree from the level's rotations (the
  polar factors of its off-diagonal blocks; on the finest level the ``Q``
  themselves). The prolongator's block row of a node is that frame, so a
  coarse unknown is the frame of its aggregate's root. Galerkin operators
  ``P^T A P`` (3x3-block again, their blocks give the next level's rotations)
  from batched 3x3 products over the pairs, and a sparse LU at the coarsest
  level.
- solve (:func:`solve`): flexible conjugate gradients, all three columns at
  once, preconditioned by a K-cycle (Notay & Vassilevski 2008): on each
  level one damped block-Jacobi step before and one after the coarse
  correction; each coarse problem is solved by up to two inner flexible-CG
  steps, which keeps the iteration count independent of the number of levels
  (a plain V-cycle with these unsmoothed prolongators does not). Every cycle
  also returns ``A z``, tracked through its own residuals (the coarse
  correction's through ``A P``), so the outer iteration needs no product of
  its own: per iteration two products with the finest operator, one with
  ``A P``, one each with ``P`` and ``P^T``.

Measured on the soft-folded water-bomb sheets of ``benchmarks/softfold.py``
(curved everywhere: the least-squares frames shrink to a two-thousandth away
from the anchor, and each must be found to 2e-9 of its size): 27-29
iterations from 10,000 to 100,000 nodes, time linear, two thirds of it in
sparse products (at 100,000 nodes 20 ms a product with the finest operator;
the whole solve 2.9 s, the setup 0.25 s). Tried and not kept, no faster:
smoothed aggregation (a fifth fewer iterations; its setup and denser coarse
levels cost more), Chebyshev smoothing, aggregates of four (a third fewer
iterations, each a third dearer), the exact solution's frames or
magnitudes in the coarse space (more iterations), block CG (as many).

Unknowns are stacked ``(3 n, m)``: rows ``3 i .. 3 i + 2`` are node ``i``'s
block, the ``m`` columns are solved together (one sparse product for all).
A caller fixes a node by decoupling it (its off-diagonal blocks zero, their
terms moved to the right-hand side): its row then reads ``d x = b`` and every
cycle keeps it exact. Pass it as ``isolated`` so that it is aggregated alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import blas
from scipy.sparse.linalg import splu

from fabkit.softfold.rotations import nearest_rotations

COARSEST_NODES = 1200
"""Levels are added until one has at most this many nodes; that one is factored (SuperLU)."""
JACOBI_DAMPING = 0.8
"""Damping of the block-Jacobi smoother, ``4 / (3 lambda_max)`` for the finest level's
``lambda_max(D^-1 A)`` (measured 1.47; the coarse levels' 1.73 would want 0.77, no faster)."""
K_CYCLE_REDUCTION = 0.25
"""An inner K-cycle takes its second flexible-CG step only if the first one left more
than this share of the residual (Notay & Vassilevski's threshold; 0.5 and 1, that is
V-cycles, need 15% and 45% more iterations)."""
SCALE_FLOOR = 1e-4
"""In the stopping test, node scales below this share of the largest count as this share:
rotations of much smaller least-squares frames are not determined in double precision
(by any solver; strongly curved fields shrink frames by 1e-10 and more)."""
SCALE_REFRESH = 4
"""Iterations between updates of the nodes' frame scales in the stopping test (renewed
before stopping)."""
BATCH = 4096
"""Blocks per batch in the batched 3x3 products (a batch's temporaries stay in cache)."""

_I3 = np.arange(3)


# ------------------------------------------------------------------ layouts
def _transpose(blocks: NDArray) -> NDArray:
    return np.transpose(blocks, (0, 2, 1))


def _index_type(size: int) -> type:
    return np.int32 if size < 2**31 else np.int64


def _block_layout(
    rows: NDArray, cols: NDArray, source: NDArray, transposed: NDArray, n_rows: int, n_cols: int
) -> tuple[NDArray, NDArray, NDArray]:
    """CSR layout of a matrix of 3x3 blocks from a stack of source blocks.

    Block ``k`` sits at ``(rows[k], cols[k])`` (no duplicates) and is source
    block ``source[k]``, transposed where ``transposed[k]``. Returns ``(order,
    indptr, indices)``: the CSR data of the ``(3 n_rows, 3 n_cols)`` matrix is
    ``blocks.ravel()[order]`` for the source blocks ``(S, 3, 3)``. Built from
    a sort of the blocks, not of their entries.
    """
    srt = np.lexsort((cols, rows))
    r, c, s, t = rows[srt], cols[srt], source[srt], transposed[srt]
    count = np.bincount(r, minlength=n_rows)
    within = np.arange(len(r)) - (np.cumsum(count) - count)[r]  # position in the block row
    indptr = np.zeros(3 * n_rows + 1, dtype=np.int64)
    np.cumsum(np.repeat(3 * count, 3), out=indptr[1:])
    position = (indptr[3 * r[:, None, None] + _I3[None, :, None]] + 3 * within[:, None, None] + _I3).ravel()
    entry = np.where(t[:, None, None], 3 * _I3 + _I3[:, None], 3 * _I3[:, None] + _I3)  # (K, 3, 3)
    order = np.empty(9 * len(r), dtype=np.int64)
    order[position] = (9 * s[:, None, None] + entry).ravel()
    indices = np.empty(9 * len(r), dtype=_index_type(3 * n_cols))
    indices[position] = np.broadcast_to(3 * c[:, None, None] + _I3, (len(r), 3, 3)).ravel()
    return order, indptr.astype(_index_type(len(order))), indices


def _closed_neighbourhoods(pairs: NDArray, n: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """CSR of the graph with self loops: ``(indptr, neighbour, pair, row)`` per entry (pair -1 on loops)."""
    a, b = pairs[:, 0], pairs[:, 1]
    rows = np.r_[a, b, np.arange(n)]
    cols = np.r_[b, a, np.arange(n)]
    pair = np.r_[np.arange(len(a)), np.arange(len(a)), np.full(n, -1)]
    order = np.lexsort((cols, rows))
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return indptr, cols[order], pair[order], rows[order]


# ---------------------------------------------------------------- structure
def independent_set(indptr: NDArray, neighbour: NDArray, rank: NDArray, distance: int) -> NDArray[np.int64]:
    """A maximal set of nodes pairwise more than ``distance`` edges apart (sorted indices).

    ``indptr``/``neighbour``: the CSR of the graph *with* self loops; ``rank``
    (n,): distinct priorities. Each round, an undecided node joins when it has
    the highest priority among the undecided nodes within ``distance`` and no
    member is that close; nodes within ``distance`` of a member drop out
    (``distance`` max-propagations per round, vectorised).
    """
    n = len(rank)
    state = np.zeros(n, dtype=np.int8)  # 0 undecided, 1 in, -1 out
    starts = indptr[:-1]
    while True:
        undecided = state == 0
        if not undecided.any():
            return np.flatnonzero(state == 1)
        value = np.where(state == 1, 2 * n + rank, np.where(undecided, n + rank, -1))
        reach = value
        for _ in range(distance):
            reach = np.maximum.reduceat(reach[neighbour], starts)
        state[undecided & (reach == value)] = 1
        state[undecided & (reach >= 2 * n)] = -1


@dataclass(frozen=True, eq=False)
class Aggregation:
    """Aggregates of one level's nodes and the trees inside them.

    Attributes:
        aggregate: (n,) the aggregate of each node.
        num_aggregates: number of aggregates (the next level's nodes).
        tree: by depth: ``(nodes, parents, pairs)``, the pair (index into
            the level's pairs) joining each node to its parent.
        coarse_pairs: (Pc, 2) adjacent aggregates, ``[:, 0] < [:, 1]``, sorted.
        coarse_weights: (Pc,) summed weights of the pairs between them.
    """

    aggregate: NDArray[np.int64]
    num_aggregates: int
    tree: tuple[tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]], ...]
    coarse_pairs: NDArray[np.int64]
    coarse_weights: NDArray[np.float64]

    @classmethod
    def build(
        cls, pairs: NDArray, weights: NDArray, n: int, isolated: NDArray, distance: int = 2
    ) -> "Aggregation":
        """Aggregate around a distance-``distance`` independent set; ``isolated`` nodes stay alone.

        Depth by depth, a node next to an aggregated node joins the aggregate
        of its most strongly coupled such neighbour (so a node next to a root
        joins that root: roots are more than ``distance`` apart). Priorities
        are a fixed pseudo-random permutation (reproducible).
        """
        alone = np.zeros(n, dtype=bool)
        alone[isolated] = True
        kept = np.flatnonzero(~(alone[pairs[:, 0]] | alone[pairs[:, 1]]))
        indptr, neighbour, local_pair, row = _closed_neighbourhoods(pairs[kept], n)
        rank = np.random.default_rng(0).permutation(n)
        roots = independent_set(indptr, neighbour, rank, distance)  # isolated nodes are roots
        aggregate = np.full(n, -1, dtype=np.int64)
        aggregate[roots] = np.arange(len(roots))
        edge = local_pair >= 0
        row, neighbour, pair = row[edge], neighbour[edge], kept[local_pair[edge]]
        tree = []
        for _ in range(distance):
            open_ = (aggregate[row] < 0) & (aggregate[neighbour] >= 0)
            r, nb, p = row[open_], neighbour[open_], pair[open_]
            order = np.lexsort((-weights[p], r))  # strongest neighbour first
            r, nb, p = r[order], nb[order], p[order]
            first = np.r_[True, r[1:] != r[:-1]] if len(r) else np.zeros(0, dtype=bool)
            nodes, parents, via = r[first], nb[first], p[first]
            aggregate[nodes] = aggregate[parents]
            tree.append((nodes, parents, via))
        if (aggregate < 0).any():  # maximality puts every node within `distance` of a root
            raise AssertionError(f"node {int(np.flatnonzero(aggregate < 0)[0])} is in no aggregate")
        nc = len(roots)
        A, B = aggregate[pairs[:, 0]], aggregate[pairs[:, 1]]
        cross = A != B
        key = np.minimum(A, B)[cross] * nc + np.maximum(A, B)[cross]
        unique_keys, which = np.unique(key, return_inverse=True)
        coarse_pairs = np.column_stack([unique_keys // nc, unique_keys % nc])
        coarse_weights = np.bincount(which, weights[cross], minlength=len(unique_keys))
        return cls(aggregate, nc, tuple(tree), coarse_pairs, coarse_weights)


@dataclass(frozen=True, eq=False)
class Level:
    """One level's graph, its aggregation (None at the coarsest) and the fixed layouts of its matrices."""

    num_nodes: int
    pairs: NDArray[np.int64]
    weights: NDArray[np.float64]
    aggregation: Aggregation | None

    @cached_property
    def operator_layout(self) -> tuple[NDArray, NDArray, NDArray]:
        """CSR layout of the operator from the blocks ``[diagonal (n), off (P)]``."""
        n, a, b = self.num_nodes, self.pairs[:, 0], self.pairs[:, 1]
        nodes, pair = np.arange(n), np.arange(len(a))
        return _block_layout(
            np.r_[nodes, a, b], np.r_[nodes, b, a], np.r_[nodes, n + pair, n + pair],
            np.r_[np.zeros(n + len(a), dtype=bool), np.ones(len(a), dtype=bool)], n, n,
        )

    @cached_property
    def off_diagonal_layout(self) -> tuple[NDArray, NDArray, NDArray]:
        """CSR layout of the operator's off-diagonal part from the blocks ``off (P)``."""
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        pair = np.arange(len(a))
        return _block_layout(
            np.r_[a, b], np.r_[b, a], np.r_[pair, pair],
            np.r_[np.zeros(len(a), dtype=bool), np.ones(len(a), dtype=bool)], self.num_nodes, self.num_nodes,
        )

    @cached_property
    def transfer(self) -> "_Transfer":
        return _Transfer.build(self)


@dataclass(frozen=True, eq=False)
class _Transfer:
    """Fixed index maps of the prolongator ``P``, of ``A P`` and of the Galerkin product.

    ``A P`` has a block ``(i, J)`` for every node ``i`` and aggregate ``J`` of a
    node of its closed neighbourhood, the sum of the products ``D_i R_i``,
    ``A_ab R_b`` and ``A_ba R_a`` that land there (sources in that order:
    nodes, pairs forwards, pairs backwards). ``P^T (A P)`` sums
    ``R_i^T (AP)_iJ`` into the coarse diagonal and the coarse pairs (its upper
    triangle: the operator is symmetric).
    """

    p_indices: NDArray  # CSR column indices of P (3n x 3nc); its data is R.ravel()
    pt_order: NDArray  # P^T's data is R.ravel()[pt_order]
    pt_indptr: NDArray
    pt_indices: NDArray
    ap_sum: sp.csr_matrix  # (nAP, n + 2P): AP's blocks from the products
    ap_row: NDArray  # (nAP,) the node of each AP block
    ap_layout: tuple[NDArray, NDArray, NDArray]
    coarse_sum: sp.csr_matrix  # (nc + Pc, nAP): coarse diagonal and upper blocks from the R^T AP

    @classmethod
    def build(cls, level: Level) -> "_Transfer":
        agg = level.aggregation
        n, nc, g = level.num_nodes, agg.num_aggregates, agg.aggregate
        a, b = level.pairs[:, 0], level.pairs[:, 1]
        P = len(a)
        p_indices = np.broadcast_to(3 * g[:, None, None] + _I3, (n, 3, 3)).ravel()
        p_rows = np.repeat(np.arange(3 * n), 3)
        pt_order = np.lexsort((p_rows, p_indices))
        pt_indptr = np.zeros(3 * nc + 1, dtype=np.int64)
        np.cumsum(np.bincount(p_indices, minlength=3 * nc), out=pt_indptr[1:])
        key = np.r_[np.arange(n), a, b] * nc + np.r_[g, g[b], g[a]]
        ap_keys, ap_of_source = np.unique(key, return_inverse=True)
        ap_row, ap_col = ap_keys // nc, ap_keys % nc
        ap_sum = sp.csr_matrix(
            (np.ones(len(key)), (ap_of_source, np.arange(len(key)))), shape=(len(ap_keys), n + 2 * P)
        )
        I, J = g[ap_row], ap_col
        target = np.full(len(ap_keys), -1, dtype=np.int64)
        target[I == J] = I[I == J]
        upper = I < J
        cp = agg.coarse_pairs
        target[upper] = nc + np.searchsorted(cp[:, 0] * nc + cp[:, 1], I[upper] * nc + J[upper])
        keep = np.flatnonzero(target >= 0)
        coarse_sum = sp.csr_matrix(
            (np.ones(len(keep)), (target[keep], keep)), shape=(nc + len(cp), len(ap_keys))
        )
        plain = np.zeros(len(ap_keys), dtype=bool)
        ap_layout = _block_layout(ap_row, ap_col, np.arange(len(ap_keys)), plain, n, nc)
        it = _index_type(9 * n)
        return cls(
            p_indices.astype(it), pt_order, pt_indptr.astype(it), p_rows[pt_order].astype(it),
            ap_sum, ap_row, ap_layout, coarse_sum,
        )


@dataclass(frozen=True, eq=False)
class MultilevelStructure:
    """The fold-independent part of the hierarchy: levels from the finest to the coarsest."""

    levels: tuple[Level, ...]

    @classmethod
    def build(
        cls,
        pairs: NDArray,
        weights: NDArray,
        num_nodes: int,
        isolated: NDArray | list[int] = (),
        coarsest_nodes: int | None = None,
        distance: int = 2,
    ) -> "MultilevelStructure":
        """Aggregate the graph (pairs (P, 2), ``a < b``; weights (P,) > 0) level by level.

        ``isolated`` nodes (decoupled ones, such as a fixed node) are aggregates
        of their own on every level. Levels are added down to ``coarsest_nodes``
        (default :data:`COARSEST_NODES`). ``distance``: of the aggregates' roots
        (measured: 1, aggregates of four, needs a third fewer iterations, each
        as much dearer).
        """
        coarsest_nodes = COARSEST_NODES if coarsest_nodes is None else coarsest_nodes
        isolated = np.asarray(isolated, dtype=np.int64)
        pairs = np.asarray(pairs, dtype=np.int64)
        weights = np.asarray(weights, dtype=np.float64)
        levels = []
        n = int(num_nodes)
        while n > coarsest_nodes:
            agg = Aggregation.build(pairs, weights, n, isolated, distance)
            if agg.num_aggregates >= n:  # nothing left to merge (no pairs)
                break
            levels.append(Level(n, pairs, weights, agg))
            pairs, weights = agg.coarse_pairs, agg.coarse_weights
            isolated = np.unique(agg.aggregate[isolated])
            n = agg.num_aggregates
        levels.append(Level(n, pairs, weights, None))
        return cls(tuple(levels))

    @property
    def sizes(self) -> tuple[int, ...]:
        """Number of nodes of each level, finest first."""
        return tuple(level.num_nodes for level in self.levels)

    def prepare(self) -> None:
        """Compute every level's fixed layouts now (else on first use)."""
        for k, level in enumerate(self.levels):
            if level.aggregation is None:
                level.operator_layout
            else:
                level.transfer
                level.off_diagonal_layout if k == 0 else level.operator_layout


# ------------------------------------------------------------------ numbers
def _batched_matmul(x: NDArray, y: NDArray) -> NDArray[np.float64]:
    """``x @ y`` for stacks of 3x3 blocks (K, 3, 3), :data:`BATCH` blocks at a time."""
    out = np.empty((len(x), 3, 3))
    for start in range(0, len(x), BATCH):
        np.matmul(x[start : start + BATCH], y[start : start + BATCH], out=out[start : start + BATCH])
    return out


def local_frames(level: Level, rotations_of_pairs: Callable[[NDArray], NDArray]) -> NDArray[np.float64]:
    """Frames (n, 3, 3) relative to each aggregate's root, composed along the aggregate's tree.

    ``rotations_of_pairs(idx)`` gives the rotations ``S`` (K, 3, 3) of the
    pairs ``idx`` (the operator block ``A_ab ~ -w S``). The near-null space
    couples ``X_b = S^T X_a``, so a child ``b`` of ``a`` gets ``S^T R_a`` and a
    child ``a`` of ``b`` gets ``S R_b``; roots get the identity.
    """
    R = np.broadcast_to(np.eye(3), (level.num_nodes, 3, 3)).copy()
    for nodes, parents, via in level.aggregation.tree:
        if len(nodes):
            S = rotations_of_pairs(via)
            forward = (level.pairs[via, 0] == parents)[:, None, None]
            R[nodes] = _batched_matmul(np.where(forward, _transpose(S), S), R[parents])
    return R


@dataclass(frozen=True, eq=False)
class _LevelOperators:
    """One level's numbers.

    ``A`` is the operator, or on a level with a scalar diagonal (the finest)
    its off-diagonal part, ``diagonal`` then holding the diagonal repeated
    (3n, m); ``jacobi`` is the damped inverse diagonal ((3n, m) or
    block-diagonal); ``P``, ``PT``, ``AP`` the transfers; ``lu`` the
    factor at the coarsest level.
    """

    A: sp.csr_matrix
    diagonal: NDArray | None = None
    jacobi: NDArray | sp.csr_matrix | None = None
    P: sp.csr_matrix | None = None
    PT: sp.csr_matrix | None = None
    AP: sp.csr_matrix | None = None
    lu: object | None = None

    def apply(self, x: NDArray) -> NDArray:
        """The operator times ``x`` (3n, m)."""
        return self.A @ x if self.diagonal is None else self.A @ x + self.diagonal * x

    def smooth(self, r: NDArray) -> NDArray:
        """One damped block-Jacobi step from zero."""
        return self.jacobi * r if isinstance(self.jacobi, np.ndarray) else self.jacobi @ r


def _csr(layout: tuple[NDArray, NDArray, NDArray], blocks: NDArray, shape: tuple[int, int]) -> sp.csr_matrix:
    order, indptr, indices = layout
    return sp.csr_matrix((blocks.ravel()[order], indices, indptr), shape=shape)


def _block_diagonal(blocks: NDArray) -> sp.csr_matrix:
    n = len(blocks)
    return sp.bsr_matrix((blocks, np.arange(n), np.arange(n + 1)), shape=(3 * n, 3 * n)).tocsr()


@dataclass(frozen=True, eq=False)
class Hierarchy:
    """Operators, transfers and the coarsest LU for one set of numbers on a :class:`MultilevelStructure`."""

    structure: MultilevelStructure
    levels: tuple[_LevelOperators, ...]

    @classmethod
    def build(
        cls,
        structure: MultilevelStructure,
        diagonal: NDArray,
        off: NDArray,
        rotations: NDArray | None = None,
        columns: int = 3,
    ) -> "Hierarchy":
        """The hierarchy of the finest operator with blocks ``diagonal`` and ``off``.

        Args:
            structure: the graph's levels.
            diagonal: (n,) scalars ``d`` (diagonal blocks ``d I``) or (n, 3, 3) blocks.
            off: (P, 3, 3) the blocks ``A_ab`` of the structure's pairs.
            rotations: (P, 3, 3) the rotations ``S`` with ``A_ab ~ -w S`` if
                known (the frame system's ``Q``); else polar factors of ``-off``.
            columns: the number of right-hand sides solved together.
        """
        out = []
        scalar = np.ndim(diagonal) == 1
        blocks = diagonal[:, None, None] * np.eye(3) if scalar else np.asarray(diagonal, dtype=np.float64)
        off = np.asarray(off, dtype=np.float64)
        for k, level in enumerate(structure.levels):
            n3 = 3 * level.num_nodes
            if level.aggregation is None:
                A = _csr(level.operator_layout, np.concatenate([blocks, off]), (n3, n3))
                symmetric = {"SymmetricMode": True}
                lu = splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=symmetric)
                out.append(_LevelOperators(A, lu=lu))
                break
            if k == 0 and scalar:  # dense (3n, m): a (3n, 1) factor broadcasts slowly over short rows
                d = np.repeat(np.repeat(diagonal, 3)[:, None], columns, axis=1)
                A = _csr(level.off_diagonal_layout, off, (n3, n3))
                ops = dict(A=A, diagonal=d, jacobi=JACOBI_DAMPING / d)
            else:
                ops = dict(
                    A=_csr(level.operator_layout, np.concatenate([blocks, off]), (n3, n3)),
                    jacobi=_block_diagonal(JACOBI_DAMPING * np.linalg.inv(blocks)),
                )
            R = local_frames(level, _rotations_of(rotations, off))
            transfers, blocks, off = _coarsen(level, R, blocks, off, scalar and k == 0)
            out.append(_LevelOperators(**ops, **transfers))
            rotations = None
        return cls(structure, tuple(out))

    # ------------------------------------------------------------- cycles
    def cycle(self, k: int, r: NDArray) -> tuple[NDArray, NDArray]:
        """One V(1,1) cycle from level ``k`` (K-cycles below): ``z ~ A_k^-1 r`` (3 n_k, m) and ``A_k z``."""
        ops = self.levels[k]
        if ops.lu is not None:
            return np.ascontiguousarray(ops.lu.solve(r)), r.copy()
        below = self.levels[k + 1]
        x = ops.smooth(r)
        if ops.diagonal is None:
            r1 = r - ops.A @ x
        else:  # A x = D x + O x = omega r + O x
            r1 = ops.A @ x
            r1 *= -1.0
            _axpy(1.0 - JACOBI_DAMPING, r, r1)
        rc = ops.PT @ r1
        ec = below.lu.solve(rc) if below.lu is not None else self.kcycle(k + 1, rc)
        x += ops.P @ ec
        r1 -= ops.AP @ ec
        d = ops.smooth(r1)
        x += d
        if ops.diagonal is None:
            Az = ops.A @ d  # A z = (r - r1) + A d
            Az += r
            Az -= r1
        else:  # A d = omega r1 + O d
            Az = ops.A @ d
            Az += r
            _axpy(JACOBI_DAMPING - 1.0, r1, Az)
        return x, Az

    def kcycle(self, k: int, r: NDArray) -> NDArray:
        """Up to two flexible-CG steps on level ``k`` from zero, each preconditioned by :meth:`cycle`."""
        z1, Az1 = self.cycle(k, r)
        gamma1 = max(_dot(z1, Az1), 1e-300)
        alpha1 = _dot(z1, r) / gamma1
        r1 = _axpy(-alpha1, Az1, r.copy())
        if _dot(r1, r1) <= K_CYCLE_REDUCTION**2 * _dot(r, r):
            z1 *= alpha1
            return z1
        z2, Az2 = self.cycle(k, r1)
        beta = _dot(z2, Az1) / gamma1
        _axpy(-beta, z1, z2)
        _axpy(-beta, Az1, Az2)
        alpha2 = _dot(z2, r1) / max(_dot(z2, Az2), 1e-300)
        z1 *= alpha1
        return _axpy(alpha2, z2, z1)


def _rotations_of(rotations: NDArray | None, off: NDArray) -> Callable[[NDArray], NDArray]:
    """The rotations of pairs ``idx``: given, or the polar factors of ``-off[idx]``."""
    if rotations is not None:
        return lambda idx: rotations[idx]
    return lambda idx: nearest_rotations(-off[idx])


def _coarsen(level: Level, R: NDArray, blocks: NDArray, off: NDArray, scalar: bool):
    """The level's ``P``, ``P^T``, ``A P`` and the next level's blocks (diagonal (nc, 3, 3), off (Pc, 3, 3)).

    ``A P`` from the products ``D_i R_i``, ``A_ab R_b``, ``A_ba R_a``; the
    coarse blocks from ``R_i^T (A P)_iJ``.
    """
    t = level.transfer
    n, nc = level.num_nodes, level.aggregation.num_aggregates
    a, b = level.pairs[:, 0], level.pairs[:, 1]
    data = R.ravel()
    p_indptr = np.arange(0, 9 * n + 1, 3, dtype=t.p_indices.dtype)
    P = sp.csr_matrix((data, t.p_indices, p_indptr), shape=(3 * n, 3 * nc))
    PT = sp.csr_matrix((data[t.pt_order], t.pt_indices, t.pt_indptr), shape=(3 * nc, 3 * n))
    DR = blocks[:, 0, 0, None, None] * R if scalar else _batched_matmul(blocks, R)
    products = np.concatenate([DR, _batched_matmul(off, R[b]), _batched_matmul(_transpose(off), R[a])])
    ap_blocks = (t.ap_sum @ products.reshape(-1, 9)).reshape(-1, 3, 3)
    AP = _csr(t.ap_layout, ap_blocks, (3 * n, 3 * nc))
    restricted = _batched_matmul(_transpose(R[t.ap_row]), ap_blocks)  # R_i^T (A P)_iJ
    coarse = (t.coarse_sum @ restricted.reshape(-1, 9)).reshape(-1, 3, 3)
    diagonal = 0.5 * (coarse[:nc] + _transpose(coarse[:nc]))
    return dict(P=P, PT=PT, AP=AP), diagonal, coarse[nc:]


def _dot(a: NDArray, b: NDArray) -> float:
    """The inner product of two stacks of columns, all columns together (one CG for the block system)."""
    return float(np.dot(a.ravel(), b.ravel()))


def _axpy(alpha: float, x: NDArray, y: NDArray) -> NDArray:
    """``y += alpha x`` in place (C-contiguous arrays of one shape); returns ``y``."""
    blas.daxpy(x.ravel(), y.ravel(), a=alpha)
    return y


# -------------------------------------------------------------------- solve
def node_scale(x: NDArray) -> NDArray[np.float64]:
    """A lower bound (n,) of the smallest singular value of each node's block of ``x`` (3n, 3).

    ``|det X| / |X|_F^2 <= s1 s2 s3 / (s1 s2) = s3``. A perturbation ``E`` moves the
    block's polar factor by about ``|E| / s3`` at most.
    """
    X = x.reshape(-1, 3, 3)
    det = (
        X[:, 0, 0] * (X[:, 1, 1] * X[:, 2, 2] - X[:, 1, 2] * X[:, 2, 1])
        - X[:, 0, 1] * (X[:, 1, 0] * X[:, 2, 2] - X[:, 1, 2] * X[:, 2, 0])
        + X[:, 0, 2] * (X[:, 1, 0] * X[:, 2, 1] - X[:, 1, 1] * X[:, 2, 0])
    )
    return np.abs(det) / np.maximum(np.einsum("nij,nij->n", X, X), 1e-300)


def solve(
    hierarchy: Hierarchy, rhs: NDArray, x0: NDArray, tolerance: float, max_iterations: int
) -> tuple[NDArray | None, int]:
    """Flexible CG on the finest operator, preconditioned by :meth:`Hierarchy.cycle`.

    ``rhs``, ``x0`` (3n, 3): blocks of three columns. One CG for all columns
    together: the operator is the same for each and their spectra alike, and
    the inner products are single dot products. Stops when every node's
    preconditioned residual (about its error) is below ``tolerance`` times
    :func:`node_scale` of its block -- the error relative to the node's
    frame, which is what moves its projected rotation; at least
    :data:`SCALE_FLOOR` of the largest -- and the true residual confirms it.
    Returns ``(x, iterations)``; ``x`` is None if not converged in
    ``max_iterations``.
    """
    finest = hierarchy.levels[0]
    x = np.array(x0, dtype=np.float64, order="C")
    n = len(x) // 3
    bound = None

    def converged(z: NDArray, renew: bool) -> bool:
        nonlocal bound
        if renew or bound is None:
            scale = node_scale(x)
            bound = (tolerance * np.maximum(scale, SCALE_FLOOR * scale.max())) ** 2
        zz = z.reshape(n, -1)
        return bool(np.all(np.einsum("ij,ij->i", zz, zz) <= bound))

    r = rhs - finest.apply(x)
    z, Az = hierarchy.cycle(0, r)
    p, Ap = z, Az
    for it in range(max_iterations + 1):
        if converged(z, it % SCALE_REFRESH == 0) and converged(z, True):
            r = rhs - finest.apply(x)  # the recurrences may have drifted
            z, Az = hierarchy.cycle(0, r)
            if converged(z, False):
                return x, it
            p, Ap = z, Az  # restart from the true residual
        if it == max_iterations:
            break
        pAp = max(_dot(p, Ap), 1e-300)
        alpha = _dot(p, r) / pAp
        _axpy(alpha, p, x)
        _axpy(-alpha, Ap, r)
        z, Az = hierarchy.cycle(0, r)
        beta = -_dot(z, Ap) / pAp
        p *= beta
        p += z
        Ap *= beta
        Ap += Az
    return None, max_iterations
