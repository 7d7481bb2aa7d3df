"""Soft folding end to end: fold map -> mesh -> fold field -> global folding -> (post) -> FoldedState.

:class:`SoftFolder` holds everything that depends only on the sheet and the
hint geometry (the mesh, the node graph, the factored Laplacians, the hint
supports per sharpness), so that changing magnitudes costs only the fold
field and the two solves; :func:`softfold` is the one-call form used by
``fabkit softfold``.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InputError
from fabkit.model import CreasePattern, FoldedState
from fabkit.softfold.field import (
    Contributions,
    FieldPlan,
    HintSupport,
    MeshGeometry,
    Weighting,
    contributions,
    field_plan,
    hint_supports,
)
from fabkit.softfold.calibration import calibrate_supports
from fabkit.softfold.foldmap import FoldMap, fold_map_dict, read_fold_map
from fabkit.softfold.globalfold import FoldingGraph, FrameSolver, GlobalFold, build_graph, fold_globally
from fabkit.softfold.mesh import SheetMesh, mesh_fold_map
from fabkit.softfold.post import SurfaceMeasures, shape_matching, surface_measures

PathLike = Union[str, os.PathLike]
Normalization = Literal["curvature", "paper"]

PLANS_KEPT = 8
"""Fold-field plans (one per set of sharpness values) a :class:`SoftFolder` keeps."""


def _now() -> float:
    return time.perf_counter()


@dataclass(frozen=True, eq=False)
class SoftFoldResult:
    """A folded fold map.

    Attributes:
        state: the folded sheet; its crease pattern is the triangle mesh
            (boundary ``B``; edges along sharp hints ``M``/``V`` with the
            hint's magnitude as target angle; all others ``F``).
        fold_map: the input, with the magnitudes and sharpness used.
        alpha, theta: (V,) the fold field at the vertices (direction and
            half-angle, radians); at split vertices, the first copy's.
        measures: of the result returned (after post-processing if any).
        measures_before_post: of the global folding, when post-processing ran.
        timings: seconds per stage (``preprocessing``, ``fold_field``,
            ``global_folding``, ``post_processing``).
        stats: counts (``vertices``, ``faces``, ``constraint_vertices``,
            ``nodes``, ``split_vertices``, ``cg_iterations``) and
            ``frame_method`` (0 tree frames exact, 1 CG, 2 CG preconditioned
            by the previous factorization, 3 new factorization, 4 CG
            preconditioned by multigrid).
    """

    state: FoldedState
    fold_map: FoldMap
    alpha: NDArray[np.float64]
    theta: NDArray[np.float64]
    measures: SurfaceMeasures
    measures_before_post: SurfaceMeasures | None
    timings: Mapping[str, float]
    stats: Mapping[str, int]

    def summary(self) -> str:
        """One line for a terminal: sizes, times, measures."""
        s, t, m = self.stats, self.timings, self.measures
        post = f", post {1e3 * t['post_processing']:.0f} ms" if "post_processing" in t else ""
        return (
            f"soft folding: {s['vertices']} vertices, {s['faces']} faces, {s['constraint_vertices']} on hints; "
            f"pre-processing {1e3 * t['preprocessing']:.0f} ms, fold field {1e3 * t['fold_field']:.1f} ms, "
            f"global folding {1e3 * t['global_folding']:.0f} ms{post}; mean |K| {m.mean_abs_gauss:.2e}, "
            f"mean stretch {m.mean_stretch:.2e}, mean edge strain {m.mean_strain:.2%}"
        )

    def report(self) -> dict[str, Any]:
        """A JSON-ready summary: counts, timings (ms), measures, the fold map used."""
        out: dict[str, Any] = {
            "stats": dict(self.stats),
            "timings_ms": {k: round(1000.0 * v, 3) for k, v in self.timings.items()},
            "measures": self.measures.as_dict(),
            "fold_map": fold_map_dict(self.fold_map),
        }
        if self.measures_before_post is not None:
            out["measures_before_post"] = self.measures_before_post.as_dict()
        return out


def edge_fold_angles(
    points: NDArray[np.float64], triangles: NDArray[np.int64], edges: NDArray[np.int64], edges_triangles: NDArray
) -> NDArray[np.float64]:
    """Signed dihedral fold angles (E,) of a folded triangle mesh, valley positive, 0 on the boundary.

    ``edges_triangles`` (E, 2) lists the triangles on each side (-1 where
    none); triangles are counter-clockwise in the flat sheet, so their
    normals start at +z and a valley folds them towards each other above.
    """
    p = points[triangles]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    inner = (edges_triangles >= 0).all(axis=1)
    out = np.zeros(len(edges))
    t0, t1 = edges_triangles[inner, 0], edges_triangles[inner, 1]
    e = points[edges[inner, 1]] - points[edges[inner, 0]]
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
    # orient: n_left is the triangle that runs the edge from edges[:, 0] to edges[:, 1]
    tri0 = triangles[t0]
    a, b = edges[inner, 0], edges[inner, 1]
    runs = ((tri0 == a[:, None]) & (np.roll(tri0, -1, axis=1) == b[:, None])).any(axis=1)
    left = np.where(runs, t0, t1)
    right = np.where(runs, t1, t0)
    nl, nr = normal[left], normal[right]
    out[inner] = np.arctan2(np.einsum("ij,ij->i", np.cross(nr, nl), e), np.einsum("ij,ij->i", nl, nr))
    return out


class SoftFolder:
    """A fold map prepared for folding: mesh, node graph, factorizations, hint supports.

    Args:
        fold_map: the sheet and its hints.
        weighting: the box filter's weights: ``"area"`` (the paper's) or ``"hat"``.
        normalization: how a soft hint's fold angles are scaled:
            ``"curvature"`` (default) so that the bending integrates to the
            magnitude (see :func:`fabkit.softfold.calibration.calibrate_supports`),
            or ``"paper"``, the sum of the sharp hint's half-angles.
        frame_solver: ``"auto"`` (default: the tree frames when exact; below
            10,000 nodes a sparse LU for the first fold, then conjugate
            gradients preconditioned by it for new magnitudes; from there
            multigrid-preconditioned CG, warm-started), ``"multilevel"``,
            ``"pcg"`` or ``"direct"``; see
            :func:`fabkit.softfold.globalfold.solve_frames`.

    ``fold()`` may be called any number of times with new magnitudes or
    sharpness; supports are computed once per sharpness value, and the fold
    field's magnitude-independent parts (:func:`fabkit.softfold.field.field_plan`)
    once per set of sharpness values.
    """

    def __init__(
        self,
        fold_map: FoldMap,
        *,
        weighting: Weighting = "area",
        normalization: Normalization = "curvature",
        frame_solver: FrameSolver = "auto",
    ) -> None:
        if weighting not in ("area", "hat"):
            raise InputError(f"weighting must be 'area' or 'hat', not {weighting!r}")
        if normalization not in ("curvature", "paper"):
            raise InputError(f"normalization must be 'curvature' or 'paper', not {normalization!r}")
        start = _now()
        self.fold_map = fold_map
        self.weighting = weighting
        self.normalization = normalization
        self.frame_solver = frame_solver
        self.mesh: SheetMesh = mesh_fold_map(fold_map)
        self.geometry = MeshGeometry(self.mesh)
        self.graph: FoldingGraph = build_graph(self.mesh)
        self.graph.prepare(frame_solver)  # factors, orders, aggregates: once
        self._last: GlobalFold | None = None  # frames and factor of the last fold, for re-solves
        self._supports: dict[tuple[int, float], HintSupport] = {}
        self._plans: dict[tuple[float, ...], FieldPlan] = {}
        self._copies = _copy_table(self.graph)
        self._patterns: dict[tuple, CreasePattern] = {}
        self._plan_for([f.sharpness for f in fold_map.folds])
        self.preprocessing_time = _now() - start

    # ----------------------------------------------------------- supports
    def _supports_for(self, sharpness: list[float]) -> list[HintSupport]:
        fm = self.fold_map
        missing = [i for i, s in enumerate(sharpness) if (i, float(s)) not in self._supports]
        if missing:
            fresh = hint_supports(
                self.geometry, missing, [fm.folds[i].points for i in missing], [sharpness[i] for i in missing],
                fm.max_width, self.weighting,
            )
            if self.normalization == "curvature":
                radii = [(1.0 - sharpness[i]) * fm.max_width for i in missing]
                fresh = calibrate_supports(
                    self.graph, self.geometry, fresh, [fm.folds[i].points for i in missing], radii
                )
            for i, sup in zip(missing, fresh):
                self._supports[(i, float(sharpness[i]))] = sup
        return [self._supports[(i, float(s))] for i, s in enumerate(sharpness)]

    def _plan_for(self, sharpness: list[float]) -> FieldPlan:
        """The fold field of the supports at these sharpness values, as a function of the magnitudes."""
        key = tuple(float(s) for s in sharpness)
        if key not in self._plans:
            supports = self._supports_for(list(key))
            rows = contributions(supports, np.ones(len(supports)))  # theta: the half-angle per radian
            owner, alpha, source = _node_rows(self.graph, self._copies, rows)
            if len(self._plans) >= PLANS_KEPT:
                del self._plans[next(iter(self._plans))]  # the oldest
            self._plans[key] = field_plan(owner, alpha, rows.theta[source], rows.hint[source], self.graph.num_nodes)
        return self._plans[key]

    # -------------------------------------------------------------- field
    def node_field(
        self, magnitudes: NDArray[np.float64], sharpness: list[float]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The folding operation of every node (N,): directions and half-angles, radians."""
        return self._plan_for(sharpness).field(np.asarray(magnitudes, dtype=np.float64))

    # --------------------------------------------------------------- fold
    def fold(
        self,
        magnitudes: ArrayLike | None = None,
        sharpness: ArrayLike | None = None,
        *,
        post: bool = False,
        post_iterations: int | None = None,
    ) -> SoftFoldResult:
        """Fold with the given magnitudes (radians, one per fold; default the map's) and sharpness."""
        fm = self.fold_map
        n = len(fm.folds)
        mags = np.array([f.magnitude for f in fm.folds] if magnitudes is None else np.broadcast_to(magnitudes, n), float)
        sharp = [f.sharpness for f in fm.folds] if sharpness is None else [float(s) for s in np.broadcast_to(sharpness, n)]
        used = fm.with_folds(mags, sharp)
        t0 = _now()
        alpha, theta = self.node_field(mags, sharp)
        t1 = _now()
        last = self._last
        glob: GlobalFold = fold_globally(
            self.graph,
            alpha,
            theta,
            frame_solver=self.frame_solver,
            initial_frames=None if last is None else last.least_squares_frames,
            factor=None if last is None else last.factor,
        )
        self._last = glob
        t2 = _now()
        mesh = self.mesh
        interior = np.ones(mesh.num_vertices, dtype=bool)
        interior[mesh.edges[mesh.edges_boundary].ravel()] = False
        measure = lambda x: surface_measures(mesh.points, x, mesh.triangles, mesh.edges, interior)  # noqa: E731
        positions = glob.vertex_positions
        before = None
        timings = {"preprocessing": self.preprocessing_time, "fold_field": t1 - t0, "global_folding": t2 - t1}
        if post:
            before = measure(positions)
            t3 = _now()
            kwargs = {} if post_iterations is None else {"iterations": int(post_iterations)}
            positions = shape_matching(self.graph, alpha, theta, positions, **kwargs)
            timings["post_processing"] = _now() - t3
        cp = self._crease_pattern(used)
        angles = edge_fold_angles(positions, mesh.triangles, mesh.edges, mesh.edges_triangles)
        state = FoldedState(cp, positions, angles, 100.0)
        V = mesh.num_vertices
        stats = {
            "vertices": V,
            "faces": mesh.num_triangles,
            "constraint_vertices": int(len(mesh.constraint_vertices)),
            "nodes": self.graph.num_nodes,
            "split_vertices": int(len(self.graph.split_vertices)),
            "cg_iterations": int(glob.cg_iterations),
        }
        methods = {"tree": 0, "cg": 1, "refined": 2, "direct": 3, "multilevel": 4}
        stats["frame_method"] = methods.get(glob.frame_method, -1)
        return SoftFoldResult(state, used, alpha[:V], theta[:V], measure(positions), before, timings, stats)

    def _crease_pattern(self, fold_map: FoldMap) -> CreasePattern:
        mesh = self.mesh
        mags = np.array([f.magnitude for f in fold_map.folds])
        sharp = np.array([f.is_sharp for f in fold_map.folds], dtype=bool)
        hint = mesh.edges_hint
        on_sharp = hint >= 0
        on_sharp[on_sharp] = sharp[hint[on_sharp]]
        angle = np.where(on_sharp, mags[np.maximum(hint, 0)] if len(mags) else 0.0, 0.0)
        assign = np.where(angle > 0, "V", np.where(angle < 0, "M", "F"))
        assign = np.where(mesh.edges_boundary, "B", assign)
        angle = np.where(mesh.edges_boundary, 0.0, angle)
        key = (assign.tobytes(), angle.tobytes())
        if key not in self._patterns:
            self._patterns.clear()
            self._patterns[key] = CreasePattern(
                mesh.points,
                mesh.edges,
                assign,
                angle,
                mesh.triangles,
                frame_unit=fold_map.unit,
                metadata={"frame_title": "soft folding mesh", "fabkit:softfold": True},
            )
        return self._patterns[key]


# ------------------------------------------------------------ node rows
@dataclass(frozen=True)
class _CopyTable:
    """Copies of split vertices sorted by vertex, for expanding per-vertex rows to nodes."""

    is_split: NDArray[np.bool_]  # (V,)
    vertex: NDArray[np.int64]  # (C,) sorted
    node: NDArray[np.int64]  # (C,)
    own_hint: NDArray[np.int64]  # (C,)
    edge_alpha: NDArray[np.float64]  # (C,)


def _copy_table(graph: FoldingGraph) -> _CopyTable:
    V = graph.mesh.num_vertices
    is_split = np.zeros(V, dtype=bool)
    is_split[graph.split_vertices] = True
    nodes = np.flatnonzero(graph.node_own_hint != -2)
    order = np.argsort(graph.node_vertex[nodes], kind="stable")
    nodes = nodes[order]
    return _CopyTable(is_split, graph.node_vertex[nodes], nodes, graph.node_own_hint[nodes], graph.node_edge_alpha[nodes])


def _node_rows(graph: FoldingGraph, copies: _CopyTable, rows: Contributions) -> tuple[NDArray, NDArray, NDArray]:
    """Per-vertex contribution rows to per-node rows ``(node, alpha, source row)``.

    A whole vertex takes all its rows. A copy (on edge ``e`` of a split
    vertex) takes the row of the hint that ``e`` lies on, with the edge's
    direction, and the rows of every soft hint; a sharp hint's fold lives on
    its own edges only, so the copies between hints stay flat for it.
    """
    at_split = copies.is_split[rows.vertex]
    keep = np.flatnonzero(~at_split)
    owner = [rows.vertex[keep]]
    alpha = [rows.alpha[keep]]
    source = [keep]
    idx = np.flatnonzero(at_split)
    if len(idx):
        lo = np.searchsorted(copies.vertex, rows.vertex[idx], side="left")
        hi = np.searchsorted(copies.vertex, rows.vertex[idx], side="right")
        count = hi - lo
        r = np.repeat(idx, count)
        c = np.repeat(lo, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
        own = copies.own_hint[c] == rows.hint[r]
        take = own | ~rows.sharp[r]
        r, c, own = r[take], c[take], own[take]
        owner.append(copies.node[c])
        alpha.append(np.where(own, copies.edge_alpha[c], rows.alpha[r]))
        source.append(r)
    return np.concatenate(owner), np.concatenate(alpha), np.concatenate(source)


# ------------------------------------------------------------- one call
def softfold(
    fold_map: FoldMap | PathLike,
    *,
    post: bool = False,
    weighting: Weighting = "area",
    normalization: Normalization = "curvature",
    frame_solver: FrameSolver = "auto",
) -> SoftFoldResult:
    """Fold a fold map (or a ``.json``/``.svg`` file of one) once; see :class:`SoftFolder`."""
    if not isinstance(fold_map, FoldMap):
        fold_map = read_fold_map(fold_map)
    folder = SoftFolder(fold_map, weighting=weighting, normalization=normalization, frame_solver=frame_solver)
    return folder.fold(post=post)


def write_result(path: PathLike, result: SoftFoldResult) -> Path:
    """Write the folded sheet as ``.fold`` (folded + crease-pattern frames) or ``.obj``."""
    from fabkit.io.fold import write_folded
    from fabkit.io.mesh import write_obj

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".fold":
        write_folded(path, result.state)
    elif suffix == ".obj":
        write_obj(path, result.state)
    else:
        raise InputError(f"soft folding writes .fold or .obj, not {suffix or 'no suffix'!r}", where=str(path))
    return path


def write_report(path: PathLike, result: SoftFoldResult) -> Path:
    """Write :meth:`SoftFoldResult.report` as JSON (atomically)."""
    import json

    from fabkit.io.atomic import atomic_open

    path = Path(path)
    with atomic_open(path, "w", encoding="utf-8") as handle:
        handle.write(json.dumps(result.report(), indent=1, allow_nan=False) + "\n")
    return path
