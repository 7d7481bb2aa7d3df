"""Interactive re-solves of one fold map: a slider moves a magnitude or a sharpness, the sheet follows.

A :class:`SoftFoldSession` keeps, across changes, everything a change does
not touch:

- from the :class:`~fabkit.softfold.pipeline.SoftFolder`: the mesh, the node
  graph, the factored position Laplacian (it does not depend on the fold
  field), the hint supports per sharpness and the fold-field plans;
- the frame matrix's symbolic factorization (ordering, elimination tree,
  pattern: fixed per mesh), so that a new fold field costs one numeric
  refactorization (QDLDL's ``update``; SuperLU in the mesh's fixed order
  where ``qdldl`` is not installed);
- the pair rotations ``Q_ab`` and the local offsets ``c_ab``, ``c_ba`` of
  the last state: after a change only the pairs at a node whose folding
  operation changed are recomputed (a hint's magnitude moves the field on
  that hint's support only);
- while the pairs changed since the last factorization touch at most
  :data:`LOW_RANK_MAX` / 3 nodes (a slider on one hint), the frame solve is
  that factorization updated by the Woodbury identity: its solves with those
  nodes' unit vectors are kept, so a further move of the same slider costs two
  triangular solves and a dense solve of the nodes' size, no factorization.

Each state is the direct least-squares solution, the same as a cold
:meth:`~fabkit.softfold.pipeline.SoftFolder.fold` with the same parameters and
the direct frame solve (``"auto"``'s choice below 10,000 nodes) to rounding,
about 1e-12 of the sheet's size; ``tests/fabkit/test_softfold_session.py``
checks that. Above some 20,000 vertices a refactorization takes a large share
of a second; slider moves on one hint (the Woodbury update) stay fast. Typical use::

    session = SoftFoldSession(fold_map)
    state = session.set_magnitude(2, math.radians(75))   # fold 2 only
    state = session.set_sharpness(0, 0.4)
    state.vertex_positions                                # (V, 3), mm
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.sparse.linalg import splu

from fabkit.errors import InputError
from fabkit.model import FoldedState
from fabkit.softfold.foldmap import FoldMap
from fabkit.softfold.globalfold import (
    BATCH,
    FoldingGraph,
    _frames_from,
    _tree_frames_if_exact,
    batched_nearest_rotations,
    pair_rotations_of,
)
from fabkit.softfold.operations import fold_points
from fabkit.softfold.pipeline import SoftFolder, edge_fold_angles
from fabkit.threads import single_threaded_blas

LOW_RANK_MAX = 450
"""Largest rank (3 per node of the pairs changed since the last factorization) solved by the
Woodbury update of that factorization; beyond it the frame matrix is refactored (the dense
capacitance solve grows as the cube of the rank: at 450 it costs about a refactorization's
third at 2,000 vertices)."""


@dataclass(frozen=True, eq=False)
class SoftFoldState:
    """One folded state of a session.

    Attributes:
        magnitudes: (H,) radians, one per fold hint; ``sharpness`` (H,) in [0, 1].
        alpha, theta: (V,) the fold field at the vertices (radians).
        vertex_positions: (V, 3) the folded sheet, the map's units.
        node_positions: (N, 3); ``frames`` (N, 3, 3) the nodes' rotations.
        frame_method: ``"tree"`` (a developable field: the breadth-first
            frames are exact), ``"direct"`` (the refactored frame matrix) or
            ``"low-rank"`` (the last factorization updated for the pairs
            changed since, exactly: Woodbury).
        changed_pairs: pairs whose rotation was recomputed for this state.
        seconds: wall time of the re-solve.
    """

    magnitudes: NDArray[np.float64]
    sharpness: NDArray[np.float64]
    alpha: NDArray[np.float64]
    theta: NDArray[np.float64]
    vertex_positions: NDArray[np.float64]
    node_positions: NDArray[np.float64]
    frames: NDArray[np.float64]
    frame_method: str
    changed_pairs: int
    seconds: float


class _FrameFactor:
    """The frame matrix ``H_ff`` (fixed pattern, in the mesh's fill-reducing order) and its factor.

    The symbolic work is done once in :meth:`__init__`; :meth:`refactor`
    takes new values in the order of ``H_ff``'s CSC data (upper triangle)
    and :meth:`solve` the right-hand sides (m, 3).
    """

    def __init__(self, upper: sp.csc_matrix) -> None:
        self.upper = upper
        try:
            import qdldl
        except ImportError:  # pragma: no cover - qdldl is a dependency; SuperLU stays the fallback
            qdldl = None
        self._qdldl = qdldl.Solver(upper, upper=True) if qdldl is not None else None
        self._lu = None
        if self._qdldl is None:
            self.refactor(upper.data)

    @property
    def backend(self) -> str:
        return "qdldl" if self._qdldl is not None else "superlu"

    def refactor(self, data: NDArray[np.float64]) -> None:
        self.upper.data[:] = data
        if self._qdldl is not None:
            self._qdldl.update(self.upper, upper=True)
        else:
            full = self.upper + sp.triu(self.upper, k=1, format="csc").T
            self._lu = splu(sp.csc_matrix(full), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})

    def solve(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._qdldl is not None:
            return np.column_stack([self._qdldl.solve(np.ascontiguousarray(rhs[:, k])) for k in range(rhs.shape[1])])
        return self._lu.solve(np.ascontiguousarray(rhs))


class SoftFoldSession:
    """A fold map held for interactive changes of its hints' magnitudes and sharpness.

    Args:
        fold_map: the sheet and its hints, or a prepared :class:`SoftFolder`
            (its frame solver is not used: a session always solves directly).

    The first state (the map's own parameters) is solved on construction;
    :attr:`state` is always the current one.
    """

    def __init__(self, fold_map: FoldMap | SoftFolder) -> None:
        folder = fold_map if isinstance(fold_map, SoftFolder) else SoftFolder(fold_map)
        self.folder = folder
        graph: FoldingGraph = folder.graph
        self.graph = graph
        graph.position_system  # factored once (magnitude-independent)
        graph.bfs_levels
        structure = graph.frame_structure
        self._structure = structure
        n_pairs = len(graph.pairs)
        # H's entries: diagonal blocks (fixed), then -w Q and -w Q^T per pair (see _FrameStructure.values)
        self._values = np.concatenate(
            [(structure.diagonal[:, None, None] * np.eye(3)[None]).ravel(), np.zeros(18 * n_pairs)]
        )
        m = len(structure.inverse)
        keep = structure.ff_rows <= structure.ff_cols
        index = sp.csc_matrix(
            (np.arange(1, keep.sum() + 1, dtype=np.float64), (structure.ff_rows[keep], structure.ff_cols[keep])),
            shape=(m, m),
        )
        index.sort_indices()
        self._upper_source = structure.ff[np.flatnonzero(keep)][index.data.astype(np.int64) - 1]
        self._fa_sel = [np.flatnonzero(structure.fa_cols == j) for j in range(3)]
        self._factor: _FrameFactor | None = None
        self._last_method = ""
        self._base_Q = np.broadcast_to(np.eye(3), (n_pairs, 3, 3)).copy()  # the rotations factored
        self._base_changed = np.zeros(n_pairs, dtype=bool)  # pairs whose rotation changed since
        self._Z = np.zeros((len(structure.inverse), 0))  # columns H_0^-1 E_node, 3 per node
        self._column_of = np.full(graph.num_nodes, -1, dtype=np.int64)  # node -> its first column in _Z
        self._position = np.full(graph.num_nodes, -1, dtype=np.int64)  # node -> place in the frame order
        self._position[np.arange(graph.num_nodes) != graph.anchor] = graph.frame_order
        self._upper_pattern = index
        self._Q = np.broadcast_to(np.eye(3), (n_pairs, 3, 3)).copy()
        self._c_ab = np.zeros((n_pairs, 3))
        self._c_ba = np.zeros((n_pairs, 3))
        self._alpha = np.full(graph.num_nodes, np.nan)  # nothing computed yet: every pair changes
        self._theta = np.full(graph.num_nodes, np.nan)
        fm = folder.fold_map
        self._mags = np.array([f.magnitude for f in fm.folds], dtype=np.float64)
        self._sharp = np.array([f.sharpness for f in fm.folds], dtype=np.float64)
        self.state = self._solve()

    # ------------------------------------------------------------ changes
    @property
    def num_folds(self) -> int:
        return len(self._mags)

    def _index(self, fold: int) -> int:
        if not -self.num_folds <= fold < self.num_folds:
            raise InputError(f"fold {fold} does not exist: the map has {self.num_folds} folds (0..{self.num_folds - 1})")
        return fold % self.num_folds

    def set_magnitude(self, fold: int, magnitude: float) -> SoftFoldState:
        """Fold ``fold``'s magnitude (radians, valley positive) set; the new state."""
        mags = self._mags.copy()
        mags[self._index(fold)] = float(magnitude)
        return self.set_magnitudes(mags)

    def set_magnitudes(self, magnitudes: ArrayLike) -> SoftFoldState:
        """Every fold's magnitude (H,) or one for all, radians; the new state."""
        self._mags = np.array(np.broadcast_to(np.asarray(magnitudes, dtype=np.float64), self._mags.shape))
        self.state = self._solve()
        return self.state

    def set_sharpness(self, fold: int, sharpness: float) -> SoftFoldState:
        """Fold ``fold``'s sharpness (0 soft .. 1 sharp) set; the new state.

        A sharpness value met for the first time costs that hint's support
        (clipping and calibration, milliseconds); values seen before are kept.
        """
        sharp = self._sharp.copy()
        sharp[self._index(fold)] = float(sharpness)
        return self.set_sharpnesses(sharp)

    def set_sharpnesses(self, sharpness: ArrayLike | Sequence[float]) -> SoftFoldState:
        """Every fold's sharpness (H,) or one for all; the new state."""
        s = np.array(np.broadcast_to(np.asarray(sharpness, dtype=np.float64), self._sharp.shape))
        if ((s < 0) | (s > 1)).any():
            bad = int(np.flatnonzero((s < 0) | (s > 1))[0])
            raise InputError(f"fold {bad}: sharpness {s[bad]:g} is outside [0, 1]")
        self._sharp = s
        self.state = self._solve()
        return self.state

    def folded_state(self) -> FoldedState:
        """The current state as a :class:`FoldedState` (validated crease pattern: milliseconds more)."""
        fm = self.folder.fold_map.with_folds(self._mags, list(self._sharp))
        cp = self.folder._crease_pattern(fm)
        mesh = self.folder.mesh
        positions = self.state.vertex_positions
        angles = edge_fold_angles(positions, mesh.triangles, mesh.edges, mesh.edges_triangles)
        return FoldedState(cp, positions, angles, 100.0)

    # -------------------------------------------------------------- solve
    def _update_pairs(self, alpha: NDArray, theta: NDArray) -> int:
        """Recompute ``Q``, ``c_ab``, ``c_ba`` of the pairs at a node whose folding operation changed."""
        graph = self.graph
        a, b = graph.pairs[:, 0], graph.pairs[:, 1]
        moved = ~((alpha == self._alpha) & (theta == self._theta))
        idx = np.flatnonzero(moved[a] | moved[b])
        if not len(idx):
            return 0
        pa, pb = a[idx], b[idx]
        folded = (theta[pa] != 0) | (theta[pb] != 0)
        flat = idx[~folded]
        self._Q[flat] = np.eye(3)
        bent = idx[folded]
        if len(bent):
            self._Q[bent] = pair_rotations_of(graph, alpha, theta, bent)
        centres = graph.node_points
        for start in range(0, len(idx), BATCH):
            sl = idx[start : start + BATCH]
            qa, qb = a[sl], b[sl]
            self._c_ab[sl] = fold_points(centres[qb], centres[qa], alpha[qa], theta[qa])
            self._c_ba[sl] = fold_points(centres[qa], centres[qb], alpha[qb], theta[qb])
            self._c_ab[sl, :2] -= centres[qa]
            self._c_ba[sl, :2] -= centres[qb]
        # the frame matrix's entries of these pairs: -w Q at (a, b), -w Q^T at (b, a)
        n, P = graph.num_nodes, len(graph.pairs)
        wq = -graph.pair_weights[idx, None, None] * self._Q[idx]
        base = 9 * n + 9 * idx[:, None] + np.arange(9)
        self._values[base] = wq.reshape(-1, 9)
        self._values[base + 9 * P] = np.transpose(wq, (0, 2, 1)).reshape(-1, 9)
        self._base_changed[idx] = True
        self._alpha, self._theta = alpha, theta
        return len(idx)

    def _solve_frames(self) -> tuple[NDArray, str]:
        graph, structure = self.graph, self._structure
        # the tree's frames are a shortcut for developable fields (the direct solve gives them too, to
        # rounding): tried while the states are developable, and until the first factorization
        if self._factor is None or self._last_method == "tree":
            frames = _tree_frames_if_exact(graph, self._Q)
            if frames is not None:
                self._last_method = "tree"
                return frames, "tree"
        m = len(structure.inverse)
        vals = -self._values[structure.fa]
        rhs = np.zeros((m, 3))
        for j, sel in enumerate(self._fa_sel):
            rhs[:, j] = np.bincount(structure.fa_rows[sel], vals[sel], minlength=m)
        with single_threaded_blas():  # small dense products: waking BLAS threads costs more than they do
            x = self._low_rank_solve(rhs)
        if x is not None:
            self._last_method = "low-rank"
            return _frames_from(graph, x, structure.inverse), "low-rank"
        data = self._values[self._upper_source]
        if self._factor is None:
            pattern = self._upper_pattern.copy()
            pattern.data = data.copy()
            self._factor = _FrameFactor(pattern)
        self._factor.refactor(data)
        self._base_Q = self._Q.copy()
        self._base_changed[:] = False
        self._column_of[:] = -1
        self._last_method = "direct"
        return _frames_from(graph, self._factor.solve(rhs), structure.inverse), "direct"

    def _low_rank_solve(self, rhs: NDArray) -> NDArray | None:
        """``H_ff^-1 rhs`` from the factor of an earlier ``H_ff`` (Woodbury), or None to refactor.

        Since that factorization only the pairs in ``_base_changed`` have new
        rotations, so ``H_ff = H_0 + E M E^T`` with ``E`` the unknowns of their
        nodes (3 per node) and ``M`` their blocks' change; then
        ``H_ff^-1 b = y - Z (I + M Z_E)^-1 M y_E`` with ``y = H_0^-1 b`` and
        ``Z = H_0^-1 E`` (kept per node: the first change of a hint pays its
        nodes' columns, the next ones only a dense solve of their size).
        """
        if self._factor is None:
            return None
        graph = self.graph
        changed = np.flatnonzero(self._base_changed)
        a, b = graph.pairs[changed, 0], graph.pairs[changed, 1]
        inner = (a != graph.anchor) & (b != graph.anchor)  # pairs at the anchor only move the right-hand side
        changed, a, b = changed[inner], a[inner], b[inner]
        nodes = np.unique(np.r_[a, b])
        if 3 * len(nodes) > LOW_RANK_MAX:
            return None
        missing = nodes[self._column_of[nodes] < 0]
        used = 3 * int((self._column_of >= 0).sum())
        if used + 3 * len(missing) > LOW_RANK_MAX:
            return None
        position = self._position
        if len(missing):
            m = len(self._structure.inverse)
            if self._Z.shape[1] < used + 3 * len(missing):
                grown = np.zeros((m, LOW_RANK_MAX))
                grown[:, :used] = self._Z[:, :used]
                self._Z = grown
            for v in missing.tolist():
                e = np.zeros((m, 3))
                e[3 * position[v] + np.arange(3), np.arange(3)] = 1.0
                self._Z[:, used : used + 3] = self._factor.solve(e)
                self._column_of[v] = used
                used += 3
        y = self._factor.solve(rhs)
        if not len(nodes):
            return y
        local = np.full(graph.num_nodes, -1, dtype=np.int64)
        local[nodes] = np.arange(len(nodes))
        k = 3 * len(nodes)
        delta = -graph.pair_weights[changed, None, None] * (self._Q[changed] - self._base_Q[changed])
        r, c = np.divmod(np.arange(9), 3)
        la, lb = 3 * local[a][:, None], 3 * local[b][:, None]
        M = sp.csr_matrix(
            (np.r_[delta.reshape(-1), np.transpose(delta, (0, 2, 1)).reshape(-1)],
             (np.r_[(la + r).ravel(), (lb + r).ravel()], np.r_[(lb + c).ravel(), (la + c).ravel()])),
            shape=(k, k),
        )  # the blocks -w dQ at (a, b) and their transposes at (b, a)
        rows = (3 * position[nodes][:, None] + np.arange(3)).ravel()
        cols = (self._column_of[nodes][:, None] + np.arange(3)).ravel()
        capacitance = np.eye(k) + M @ self._Z[rows][:, cols]
        weights = np.zeros((used, 3))
        weights[cols] = np.linalg.solve(capacitance, M @ y[rows])
        return y - self._Z[:, :used] @ weights

    def _solve(self) -> SoftFoldState:
        start = time.perf_counter()
        graph = self.graph
        alpha, theta = self.folder.node_field(self._mags, list(self._sharp))
        changed = self._update_pairs(alpha, theta)
        raw, method = self._solve_frames()
        frames = batched_nearest_rotations(raw)
        a, b = graph.pairs[:, 0], graph.pairs[:, 1]
        d_ab = np.einsum("pij,pj->pi", frames[a], self._c_ab)
        d_ba = np.einsum("pij,pj->pi", frames[b], self._c_ba)
        nodes = graph.position_system.solve(graph.pairs, graph.pair_weights, d_ab, d_ba, graph.num_nodes)
        V = graph.mesh.num_vertices
        count = np.bincount(graph.node_vertex, minlength=V).astype(np.float64)
        vertex = np.column_stack([np.bincount(graph.node_vertex, nodes[:, k], minlength=V) for k in range(3)])
        return SoftFoldState(
            self._mags.copy(), self._sharp.copy(), alpha[:V], theta[:V], vertex / count[:, None], nodes, frames,
            method, changed, time.perf_counter() - start,
        )
