"""The data model: crease patterns, folded states and motions.

Field names follow FOLD 1.2. Everything here is an immutable value: frozen
dataclasses of read-only numpy arrays, validated on construction. Angles are
radians internally (valley positive, in [-pi, pi]); the FOLD reader and writer
convert to and from degrees.

Faces are stored as a padded ``(F, K)`` integer array, ``-1`` after the last
vertex of a face with fewer than ``K`` vertices; ``faces_list`` gives the
ragged form. Faces run counter-clockwise in the flat sheet.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Iterable, Mapping, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fabkit.errors import InvalidPattern, index_list


class Assignment(str, enum.Enum):
    """FOLD edge assignments."""

    BOUNDARY = "B"
    MOUNTAIN = "M"
    VALLEY = "V"
    FLAT = "F"
    UNASSIGNED = "U"
    CUT = "C"
    JOIN = "J"


ASSIGNMENTS = "BMVFUCJ"
CREASE_ASSIGNMENTS = "MVU"
INDEXED_KEYS = frozenset({"file_frames", "faceOrders", "edgeOrders"})
"""Metadata keys that refer to vertex, edge or face indices (stale after re-indexing)."""
"""Assignments of creases, the edges that are driven to fold."""


def default_fold_angles(assignments: ArrayLike) -> NDArray[np.float64]:
    """Target fold angles (E,) radians from assignments: V +pi, M -pi, others 0."""
    a = np.asarray(assignments)
    return np.where(a == "V", np.pi, np.where(a == "M", -np.pi, 0.0)).astype(np.float64)


def fold_percent(angles: ArrayLike, targets: ArrayLike) -> NDArray[np.float64]:
    """Progress of poses, in %: the crease furthest along, as a share of its target.

    ``angles`` (N, E) or (E,) radians, ``targets`` (E,) radians; edges whose
    target is 0 do not count. Returns (N,) or a 0-d array for one pose. This
    is the ``--percent`` of the command line.
    """
    angles = np.asarray(angles, dtype=np.float64)
    t = np.abs(np.asarray(targets, dtype=np.float64))
    use = t > 0
    poses = np.atleast_2d(angles)
    out = 100.0 * (np.abs(poses[:, use]) / t[use]).max(axis=1, initial=0.0)
    return out if angles.ndim == 2 else out[0]


def readonly(array: ArrayLike, dtype: Any = None) -> NDArray:
    """A read-only copy of ``array`` (optionally converted to ``dtype``), C-contiguous.

    Always a copy, so freezing it never freezes the caller's array.
    """
    out = np.array(array, dtype=dtype, order="C", copy=True)
    out.flags.writeable = False
    return out



def pad_faces(faces: Sequence[Sequence[int]] | NDArray) -> NDArray[np.int64]:
    """Ragged face lists to a padded ``(F, K)`` int array with ``-1`` fill."""
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        return faces.astype(np.int64)
    faces = [list(f) for f in faces]
    width = max((len(f) for f in faces), default=3)
    out = np.full((len(faces), width), -1, dtype=np.int64)
    for i, f in enumerate(faces):
        out[i, : len(f)] = f
    return out


def polygon_signed_areas(points: NDArray, faces: NDArray) -> NDArray[np.float64]:
    """Shoelace signed areas (F,) of padded faces over 2D ``points`` (V, 2)."""
    if len(faces) == 0:
        return np.zeros(0)
    valid = faces >= 0
    idx = np.where(valid, faces, 0)
    # next vertex of each corner, wrapping within the face's own length
    sizes = valid.sum(axis=1)
    cols = np.arange(faces.shape[1])
    next_cols = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    nxt = np.take_along_axis(idx, next_cols, axis=1)
    x, y = points[idx, 0], points[idx, 1]
    xn, yn = points[nxt, 0], points[nxt, 1]
    return 0.5 * np.where(valid, x * yn - xn * y, 0.0).sum(axis=1)


def face_corners(faces: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Corners of padded faces: (face index, vertex, next vertex), each (C,)."""
    valid = faces >= 0
    sizes = valid.sum(axis=1)
    cols = np.arange(faces.shape[1])
    next_cols = np.where(cols[None, :] + 1 < sizes[:, None], cols[None, :] + 1, 0)
    nxt = np.take_along_axis(faces, next_cols, axis=1)
    face_ids = np.broadcast_to(np.arange(len(faces))[:, None], faces.shape)
    return face_ids[valid], faces[valid], nxt[valid]


@dataclass(frozen=True)
class VertexFans:
    """Edges around every vertex in counter-clockwise order, as CSR arrays.

    For vertex ``v`` the slice ``offsets[v]:offsets[v+1]`` indexes ``edges``
    (E ids), ``neighbors`` (the other end), ``directions`` (radians, atan2 of
    the edge direction, increasing) and ``sector_angles`` (radians, the angle
    from that edge to the next one counter-clockwise, wrapping around).
    """

    offsets: NDArray[np.int64]
    edges: NDArray[np.int64]
    neighbors: NDArray[np.int64]
    directions: NDArray[np.float64]
    sector_angles: NDArray[np.float64]

    def of(self, vertex: int) -> slice:
        """Slice of the CSR arrays that belongs to ``vertex``."""
        return slice(int(self.offsets[vertex]), int(self.offsets[vertex + 1]))

    @property
    def degrees(self) -> NDArray[np.int64]:
        """Number of edges at each vertex (V,)."""
        return np.diff(self.offsets)


@dataclass(frozen=True, eq=False)
class CreasePattern:
    """A flat crease pattern: a planar straight-line graph with faces.

    Attributes:
        vertices_coords: (V, 2) float, flat positions in ``frame_unit``.
        edges_vertices: (E, 2) int vertex indices.
        edges_assignment: (E,) one-letter FOLD assignments (``B M V F U C J``).
        edges_foldAngle: (E,) float, target fold angles in radians,
            valley positive; default +-pi by assignment.
        faces_vertices: (F, K) int, padded with -1, counter-clockwise; built
            from the planar graph when not given.
        frame_unit: FOLD ``frame_unit`` (default ``"mm"``).
        metadata: FOLD keys fabkit does not model, kept for writing back.

    Raises:
        InvalidPattern: naming the offending indices, when the arrays do not
            form a valid planar crease pattern.
    """

    vertices_coords: NDArray[np.float64]
    edges_vertices: NDArray[np.int64]
    edges_assignment: NDArray[np.str_] | None = None
    edges_foldAngle: NDArray[np.float64] | None = None
    faces_vertices: NDArray[np.int64] | None = None
    frame_unit: str = "mm"
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        coords = np.asarray(self.vertices_coords, dtype=np.float64)
        if coords.ndim != 2 or coords.shape[1] not in (2, 3):
            raise InvalidPattern(f"vertices_coords must be (V, 2), got shape {coords.shape}")
        if coords.shape[1] == 3:
            z = np.abs(coords[:, 2])
            if len(z) and z.max() > 1e-9 * max(1.0, float(np.abs(coords[:, :2]).max())):
                bad = np.flatnonzero(z > 1e-9 * max(1.0, float(np.abs(coords[:, :2]).max())))
                raise InvalidPattern(
                    f"a crease pattern is flat: vertices {index_list(bad)} have z != 0", vertices=bad
                )
            coords = coords[:, :2]
        if not np.isfinite(coords).all():
            bad = np.flatnonzero(~np.isfinite(coords).all(axis=1))
            raise InvalidPattern(f"vertices {index_list(bad)} have non-finite coordinates", vertices=bad)

        edges = np.asarray(self.edges_vertices)
        if edges.size == 0:
            edges = edges.reshape(0, 2)
        if edges.ndim != 2 or edges.shape[1] != 2:
            raise InvalidPattern(f"edges_vertices must be (E, 2), got shape {edges.shape}")
        if not np.issubdtype(edges.dtype, np.integer):
            if not np.all(np.equal(np.mod(edges, 1), 0)):
                raise InvalidPattern("edges_vertices must hold integer vertex indices")
        edges = edges.astype(np.int64)
        n_e = len(edges)

        assignment = self.edges_assignment
        if assignment is None:
            assignment = np.full(n_e, "U")
        assignment = np.asarray(assignment, dtype=str).reshape(-1) if n_e else np.zeros(0, "<U1")
        long = np.flatnonzero(np.char.str_len(assignment) != 1) if n_e else []
        if len(long):
            raise InvalidPattern(
                f"edges {index_list(long)} have assignment {str(assignment[long[0]])!r}, not one letter",
                edges=long,
            )
        assignment = np.char.upper(assignment.astype("<U1"))
        if assignment.shape != (n_e,):
            raise InvalidPattern(f"edges_assignment has {assignment.size} entries for {n_e} edges")
        bad = np.flatnonzero(~np.isin(assignment, list(ASSIGNMENTS)))
        if len(bad):
            raise InvalidPattern(
                f"edges {index_list(bad)} have unknown assignment {str(assignment[bad[0]])!r} "
                f"(FOLD knows {', '.join(ASSIGNMENTS)})",
                edges=bad,
            )

        angles = self.edges_foldAngle
        angles = default_fold_angles(assignment) if angles is None else np.asarray(angles, dtype=np.float64)
        if angles.shape != (n_e,):
            raise InvalidPattern(f"edges_foldAngle has {angles.size} entries for {n_e} edges")
        bad = np.flatnonzero(~np.isfinite(angles) | (np.abs(angles) > np.pi * (1 + 1e-12)))
        if len(bad):
            raise InvalidPattern(
                f"edges {index_list(bad)} have fold angle {np.degrees(angles[bad[0]]):g} deg "
                "outside [-180, 180]",
                edges=bad,
            )
        angles = np.clip(angles, -np.pi, np.pi)

        _validate_graph(coords, edges)
        faces = self.faces_vertices
        faces = faces_from_graph(coords, edges, assignment) if faces is None else pad_faces(faces)
        _validate_faces(coords, edges, faces)

        set_("vertices_coords", readonly(coords))
        set_("edges_vertices", readonly(edges))
        set_("edges_assignment", readonly(assignment))
        set_("edges_foldAngle", readonly(angles))
        set_("faces_vertices", readonly(faces))
        set_("metadata", MappingProxyType(dict(self.metadata)))

    # ------------------------------------------------------------------ sizes
    @property
    def num_vertices(self) -> int:
        return len(self.vertices_coords)

    @property
    def num_edges(self) -> int:
        return len(self.edges_vertices)

    @property
    def num_faces(self) -> int:
        return len(self.faces_vertices)

    @cached_property
    def faces_sizes(self) -> NDArray[np.int64]:
        """Number of vertices of each face (F,)."""
        return readonly((self.faces_vertices >= 0).sum(axis=1))

    @property
    def faces_list(self) -> list[list[int]]:
        """Faces as ragged lists of vertex indices."""
        return [row[:n].tolist() for row, n in zip(self.faces_vertices, self.faces_sizes)]

    @cached_property
    def edges_length(self) -> NDArray[np.float64]:
        """Edge lengths (E,) in ``frame_unit``."""
        u, v = self.edges_vertices.T
        return readonly(np.linalg.norm(self.vertices_coords[v] - self.vertices_coords[u], axis=1))

    @cached_property
    def faces_area(self) -> NDArray[np.float64]:
        """Face areas (F,), positive for counter-clockwise faces."""
        return readonly(polygon_signed_areas(self.vertices_coords, self.faces_vertices))

    @property
    def bounds(self) -> NDArray[np.float64]:
        """``[[xmin, ymin], [xmax, ymax]]`` of the sheet."""
        return np.array([self.vertices_coords.min(axis=0), self.vertices_coords.max(axis=0)])

    # --------------------------------------------------------------- topology
    @cached_property
    def faces_edges(self) -> NDArray[np.int64]:
        """Edge of each face side (F, K), side i from vertex i to i+1, -1 padded."""
        face_ids, a, b = face_corners(self.faces_vertices)
        out = np.full(self.faces_vertices.shape, -1, dtype=np.int64)
        out[self.faces_vertices >= 0] = _edge_ids(self.edges_vertices, self.num_vertices, a, b)
        return readonly(out)

    @cached_property
    def edges_faces(self) -> NDArray[np.int64]:
        """Faces on each side of every edge (E, 2): [left, right], -1 where none.

        Left is the face that runs the edge from ``edges_vertices[e, 0]`` to
        ``[e, 1]`` (counter-clockwise faces have their interior on the left).
        """
        face_ids, a, b = face_corners(self.faces_vertices)
        eids = _edge_ids(self.edges_vertices, self.num_vertices, a, b)
        forward = self.edges_vertices[eids, 0] == a
        out = np.full((self.num_edges, 2), -1, dtype=np.int64)
        out[eids[forward], 0] = face_ids[forward]
        out[eids[~forward], 1] = face_ids[~forward]
        return readonly(out)

    @cached_property
    def boundary_edges(self) -> NDArray[np.bool_]:
        """Edges (E,) with paper on one side only, or assigned B or C."""
        one_sided = (self.edges_faces < 0).any(axis=1)
        return readonly(one_sided | np.isin(self.edges_assignment, ["B", "C"]))

    @cached_property
    def boundary_vertices(self) -> NDArray[np.bool_]:
        """Vertices (V,) on a boundary edge, or on no edge at all."""
        mask = np.ones(self.num_vertices, dtype=bool)
        used = np.zeros(self.num_vertices, dtype=bool)
        used[self.edges_vertices.ravel()] = True
        mask[:] = ~used
        mask[self.edges_vertices[self.boundary_edges].ravel()] = True
        return readonly(mask)

    @cached_property
    def interior_vertices(self) -> NDArray[np.int64]:
        """Indices of the interior vertices (V_in,)."""
        return readonly(np.flatnonzero(~self.boundary_vertices))

    @cached_property
    def interior_edges(self) -> NDArray[np.int64]:
        """Indices of the non-boundary edges (E_in,): creases and facet edges."""
        return readonly(np.flatnonzero(~self.boundary_edges))

    @cached_property
    def vertex_fans(self) -> VertexFans:
        """Edges around each vertex in counter-clockwise order with sector angles."""
        return vertex_fans(self.vertices_coords, self.edges_vertices)

    @cached_property
    def num_components(self) -> int:
        """Number of connected pieces of the sheet (by edges)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        n = self.num_vertices
        u, v = self.edges_vertices.T
        graph = coo_matrix((np.ones(len(u)), (u, v)), shape=(n, n))
        return int(connected_components(graph, directed=False)[0])

    @cached_property
    def num_holes(self) -> int:
        """Holes in the sheet, from Euler's relation V - E + F = components - holes."""
        used = np.zeros(self.num_vertices, dtype=bool)
        used[self.edges_vertices.ravel()] = True
        isolated = int((~used).sum())
        chi = self.num_vertices - isolated - self.num_edges + self.num_faces
        return max(0, (self.num_components - isolated) - chi)

    # ----------------------------------------------------------- derivations
    def with_changes(self, **changes: Any) -> "CreasePattern":
        """A copy with some fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def is_triangulated(self) -> bool:
        return bool(self.faces_vertices.shape[1] == 3)

    def triangulated(self) -> "CreasePattern":
        """The same sheet with every face split into triangles.

        Added diagonals are assigned ``F`` with fold angle 0. Existing vertex
        and edge indices are kept; new edges are appended. Convex faces are
        split along their shortest diagonals from a fan; non-convex faces by
        ear clipping.
        """
        if self.is_triangulated:
            return self
        triangles, diagonals = triangulate_faces(self.vertices_coords, self.faces_list)
        diagonals = np.asarray(diagonals, dtype=np.int64).reshape(-1, 2)
        keep = {
            k: v
            for k, v in self.metadata.items()
            if not k.startswith(("faces_", "edges_", "vertices_")) and k not in INDEXED_KEYS
        }
        return CreasePattern(
            self.vertices_coords,
            np.vstack([self.edges_vertices, diagonals]),
            np.concatenate([self.edges_assignment, np.full(len(diagonals), "F")]),
            np.concatenate([self.edges_foldAngle, np.zeros(len(diagonals))]),
            np.asarray(triangles, dtype=np.int64).reshape(-1, 3),
            frame_unit=self.frame_unit,
            metadata=keep,
        )

    @classmethod
    def from_segments(
        cls,
        segments: ArrayLike,
        assignments: Sequence[str],
        fold_angles: ArrayLike | None = None,
        *,
        tolerance: float | None = None,
        frame_unit: str = "mm",
    ) -> "CreasePattern":
        """Build a pattern from loose segments (S, 2, 2): snapped and split where they cross."""
        from fabkit.planar import planarize

        vertices, edges, assign, angles = planarize(segments, assignments, fold_angles, tolerance=tolerance)
        return cls(vertices, edges, assign, angles, frame_unit=frame_unit)


@dataclass(frozen=True, eq=False)
class FoldedState:
    """A crease pattern in a folded position.

    Attributes:
        crease_pattern: the flat sheet; indices are its indices.
        vertices_coords: (V, 3) float positions in ``crease_pattern.frame_unit``.
        edges_foldAngle: (E,) float current fold angles, radians, valley positive.
        percent: how far along its motion this state is (0-100), if known.
    """

    crease_pattern: CreasePattern
    vertices_coords: NDArray[np.float64]
    edges_foldAngle: NDArray[np.float64] | None = None
    percent: float | None = None

    def __post_init__(self) -> None:
        cp = self.crease_pattern
        coords = np.asarray(self.vertices_coords, dtype=np.float64)
        if coords.ndim == 2 and coords.shape[1] == 2:
            coords = np.column_stack([coords, np.zeros(len(coords))])
        if coords.shape != (cp.num_vertices, 3):
            raise InvalidPattern(
                f"folded vertices_coords has shape {coords.shape}, expected ({cp.num_vertices}, 3)"
            )
        if not np.isfinite(coords).all():
            bad = np.flatnonzero(~np.isfinite(coords).all(axis=1))
            raise InvalidPattern(f"folded vertices {index_list(bad)} are not finite", vertices=bad)
        angles = self.edges_foldAngle
        angles = np.zeros(cp.num_edges) if angles is None else np.asarray(angles, dtype=np.float64)
        if angles.shape != (cp.num_edges,):
            raise InvalidPattern(f"folded edges_foldAngle has {angles.size} entries for {cp.num_edges} edges")
        object.__setattr__(self, "vertices_coords", readonly(coords))
        object.__setattr__(self, "edges_foldAngle", readonly(angles))

    @classmethod
    def flat(cls, crease_pattern: CreasePattern) -> "FoldedState":
        """The unfolded state: z = 0, every fold angle 0."""
        return cls(crease_pattern, crease_pattern.vertices_coords, None, 0.0)


@dataclass(frozen=True, eq=False)
class Motion:
    """A sampled folding motion.

    Attributes:
        crease_pattern: the flat sheet.
        vertices_coords: (N, V, 3) positions of each state.
        edges_foldAngle: (N, E) fold angles of each state, radians.
        percents: (N,) progress of each state, 0-100.
    """

    crease_pattern: CreasePattern
    vertices_coords: NDArray[np.float64]
    edges_foldAngle: NDArray[np.float64]
    percents: NDArray[np.float64]

    def __post_init__(self) -> None:
        cp = self.crease_pattern
        coords = np.asarray(self.vertices_coords, dtype=np.float64)
        angles = np.asarray(self.edges_foldAngle, dtype=np.float64)
        percents = np.asarray(self.percents, dtype=np.float64)
        n = len(percents)
        if coords.shape != (n, cp.num_vertices, 3) or angles.shape != (n, cp.num_edges):
            raise InvalidPattern(
                f"motion arrays disagree: {n} percents, coords {coords.shape}, angles {angles.shape}"
            )
        object.__setattr__(self, "vertices_coords", readonly(coords))
        object.__setattr__(self, "edges_foldAngle", readonly(angles))
        object.__setattr__(self, "percents", readonly(percents))

    def __len__(self) -> int:
        return len(self.percents)

    def state(self, i: int) -> FoldedState:
        """State ``i`` of the motion."""
        return FoldedState(self.crease_pattern, self.vertices_coords[i], self.edges_foldAngle[i], float(self.percents[i]))

    @property
    def final(self) -> FoldedState:
        return self.state(len(self) - 1)

    @classmethod
    def from_states(cls, states: Sequence[FoldedState]) -> "Motion":
        """Stack folded states of one crease pattern into a motion."""
        cp = states[0].crease_pattern
        return cls(
            cp,
            np.stack([s.vertices_coords for s in states]),
            np.stack([s.edges_foldAngle for s in states]),
            np.array([np.nan if s.percent is None else s.percent for s in states]),
        )


PatternLike = Union[CreasePattern, FoldedState]


# ----------------------------------------------------------------- topology
def _edge_keys(edges: NDArray, n_vertices: int) -> NDArray[np.int64]:
    lo, hi = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
    return lo * n_vertices + hi


def _edge_ids(edges: NDArray, n_vertices: int, a: NDArray, b: NDArray) -> NDArray[np.int64]:
    """Ids of the edges joining a[i] and b[i]; raises where no such edge exists."""
    keys = _edge_keys(edges, n_vertices)
    order = np.argsort(keys, kind="stable")
    query = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    pos = np.clip(np.searchsorted(keys, query, sorter=order), 0, max(len(keys) - 1, 0))
    if len(keys) == 0:
        found = np.zeros(len(query), dtype=bool)
    else:
        found = keys[order[pos]] == query
    if not found.all():
        i = int(np.flatnonzero(~found)[0])
        raise InvalidPattern(
            f"face side {int(a[i])}-{int(b[i])} is not an edge", vertices=(int(a[i]), int(b[i]))
        )
    return order[pos]


def vertex_fans(coords: NDArray, edges: NDArray) -> VertexFans:
    """Counter-clockwise edge order and sector angles around every vertex."""
    n_v, n_e = len(coords), len(edges)
    origin = np.concatenate([edges[:, 0], edges[:, 1]])
    target = np.concatenate([edges[:, 1], edges[:, 0]])
    eid = np.concatenate([np.arange(n_e), np.arange(n_e)])
    d = coords[target] - coords[origin]
    direction = np.arctan2(d[:, 1], d[:, 0])
    order = np.lexsort((direction, origin))
    origin, target, eid, direction = origin[order], target[order], eid[order], direction[order]
    offsets = np.zeros(n_v + 1, dtype=np.int64)
    np.cumsum(np.bincount(origin, minlength=n_v), out=offsets[1:])
    # next direction within the vertex's group, wrapping to the first
    idx = np.arange(len(origin))
    nxt = idx + 1
    last = offsets[origin + 1] - 1
    nxt = np.where(idx == last, offsets[origin], nxt)
    sector = direction[nxt] - direction
    sector = np.where(sector <= 0, sector + 2 * np.pi, sector)
    return VertexFans(
        readonly(offsets), readonly(eid), readonly(target), readonly(direction), readonly(sector)
    )


def faces_from_graph(coords: NDArray, edges: NDArray, assignments: NDArray | None = None) -> NDArray[np.int64]:
    """Faces (padded, counter-clockwise) of a planar straight-line graph.

    Traces every half-edge cycle (next = the edge just clockwise of the twin at
    the far vertex); keeps the counter-clockwise cycles, except holes: cycles
    bounded only by ``B``/``C`` edges whose other sides all belong to faces.
    """
    n_e = len(edges)
    if n_e == 0:
        return np.zeros((0, 3), dtype=np.int64)
    fans = vertex_fans(coords, edges)
    # half-edge h in fan order: origin o(h), target t(h). position of each half-edge
    origin = np.repeat(np.arange(len(coords)), fans.degrees)
    target = fans.neighbors
    n_h = len(origin)
    # locate twin: half-edge (t, o)
    key = origin * len(coords) + target
    order = np.argsort(key)
    twin_key = target * len(coords) + origin
    twin = order[np.searchsorted(key, twin_key, sorter=order)]
    # next(h) = the half-edge preceding twin(h) in CCW order at t(h) (i.e. clockwise from twin)
    prev_in_fan = np.arange(n_h) - 1
    first = fans.offsets[origin]
    prev_in_fan = np.where(np.arange(n_h) == first, fans.offsets[origin + 1] - 1, prev_in_fan)
    nxt = prev_in_fan[twin]
    cycle_of_h, position = _permutation_cycles(nxt)
    n_cycles = int(cycle_of_h.max()) + 1
    # signed area of every cycle from its half-edges (no padding of the huge outer cycle)
    o, t = coords[origin], coords[target]
    cross = o[:, 0] * t[:, 1] - t[:, 0] * o[:, 1]
    area = 0.5 * np.bincount(cycle_of_h, weights=cross, minlength=n_cycles)
    scale = max(1.0, float(np.ptp(coords, axis=0).max())) ** 2
    ccw = area > 1e-12 * scale
    if assignments is not None:
        border = np.isin(np.asarray(assignments)[fans.edges], ["B", "C"])
        # a hole: a CCW cycle of B/C edges only, with paper (a CCW cycle) beyond every edge
        not_hole = ~border | ~ccw[cycle_of_h[twin]]
        hole = np.bincount(cycle_of_h, weights=not_hole, minlength=n_cycles) == 0
        ccw &= ~hole
    kept = np.flatnonzero(ccw[cycle_of_h])
    order = kept[np.lexsort((position[kept], cycle_of_h[kept]))]
    sizes = np.bincount(cycle_of_h[order], minlength=n_cycles)[np.flatnonzero(ccw)]
    out = np.full((len(sizes), max(int(sizes.max(initial=0)), 3)), -1, dtype=np.int64)
    rows = np.repeat(np.arange(len(sizes)), sizes)
    cols = np.arange(len(order)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    out[rows, cols] = origin[order]
    return out


def _permutation_cycles(nxt: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Cycles of a permutation (N,): the cycle of each element, numbered by their smallest
    element, and its position along the cycle from that element (list ranking by pointer
    jumping, O(N log N), no Python loop over elements)."""
    n = len(nxt)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(n), (np.arange(n), nxt)), shape=(n, n))
    labels = connected_components(graph, directed=False)[1]
    root = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(root, labels, np.arange(n))
    cycle = np.empty_like(labels)
    cycle[np.argsort(root, kind="stable")] = np.arange(len(root))
    is_root = root[labels] == np.arange(n)
    prev = np.empty(n, dtype=np.int64)
    prev[nxt] = np.arange(n)
    jump = np.where(is_root, np.arange(n), prev)
    dist = (~is_root).astype(np.int64)
    while True:
        step = dist[jump]
        if not step.any():
            break
        dist = dist + step
        jump = jump[jump]
    return cycle[labels].astype(np.int64), dist


def _validate_graph(coords: NDArray, edges: NDArray) -> None:
    n_v = len(coords)
    if len(edges) and (edges.min() < 0 or edges.max() >= n_v):
        bad = np.flatnonzero((edges < 0).any(axis=1) | (edges >= n_v).any(axis=1))
        raise InvalidPattern(
            f"edges {index_list(bad)} refer to vertex {int(edges[bad[0]].max())} "
            f"but there are {n_v} vertices",
            edges=bad,
        )
    bad = np.flatnonzero(edges[:, 0] == edges[:, 1])
    if len(bad):
        raise InvalidPattern(f"edges {index_list(bad)} join a vertex to itself", edges=bad)
    keys = _edge_keys(edges, n_v)
    uniq, first, counts = np.unique(keys, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = np.flatnonzero(np.isin(keys, uniq[counts > 1]))
        raise InvalidPattern(f"edges {index_list(dup)} are duplicates of one another", edges=dup)
    if n_v > 1:
        extent = float(np.ptp(coords, axis=0).max())
        pair = coincident_pair(coords, 1e-9 * max(extent, 1.0))
        if pair is not None:
            i, j = pair
            raise InvalidPattern(
                f"vertices {int(i)} and {int(j)} coincide at ({coords[i, 0]:g}, {coords[i, 1]:g})",
                vertices=(int(i), int(j)),
            )
    _check_crossings(coords, edges)


def coincident_pair(coords: NDArray, tol: float) -> tuple[int, int] | None:
    """The first pair ``(i, j)``, i < j, of points (V, 2) at most ``tol`` apart, or None.

    Points are binned on a grid of cell ``tol``: a close pair lies in one cell or in two
    neighbouring ones, so only points whose cell or a neighbour's holds another point are
    measured (in a valid pattern, none). Exact, without a spatial tree (scipy.spatial costs
    more to import than a pattern costs to check).
    """
    pts = np.asarray(coords, dtype=np.float64)
    cells = np.floor((pts - pts.min(axis=0)) / tol).astype(np.int64) + 1
    span = int(cells[:, 1].max()) + 2
    key = cells[:, 0] * span + cells[:, 1]
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    best: tuple[int, int] | None = None
    for dx, dy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
        target = key + (dx * span + dy)
        lo = np.searchsorted(sorted_key, target, "left")
        hi = np.searchsorted(sorted_key, target, "right")
        for i in np.flatnonzero(hi - lo > (1 if dx == dy == 0 else 0)):
            js = order[lo[i]:hi[i]]
            js = js[js != i]
            close = js[np.hypot(*(pts[js] - pts[i]).T) <= tol]
            for j in close:
                pair = (int(min(i, j)), int(max(i, j)))
                best = pair if best is None or pair < best else best
    return best


def _check_crossings(coords: NDArray, edges: NDArray) -> None:
    """Raise if two edges meet anywhere but at a shared end vertex.

    Edges leaving one vertex in the same direction overlap
    (:func:`_check_overlaps_at_vertices`); other candidate pairs come from
    bounding boxes (an STRtree) and are cleared by orientation signs
    (:func:`_segments_apart`), and only the pairs those cannot clear -- the
    ones that meet, or come within rounding of it -- go to GEOS's exact
    predicate.
    """
    if len(edges) < 2:
        return
    import shapely

    lines = shapely.linestrings(np.stack([coords[edges[:, 0]], coords[edges[:, 1]]], axis=1))
    a, b = shapely.STRtree(lines).query(lines)
    keep = a < b
    a, b = a[keep], b[keep]
    _check_overlaps_at_vertices(coords, edges)
    ea, eb = edges[a], edges[b]
    shared = (ea[:, 0] == eb[:, 0]) | (ea[:, 0] == eb[:, 1]) | (ea[:, 1] == eb[:, 0]) | (ea[:, 1] == eb[:, 1])
    cross_a, cross_b = a[~shared], b[~shared]
    doubtful = ~_segments_apart(coords[edges[cross_a]], coords[edges[cross_b]])
    cross_a, cross_b = cross_a[doubtful], cross_b[doubtful]
    meets = shapely.intersects(lines[cross_a], lines[cross_b])
    cross_a, cross_b = cross_a[meets], cross_b[meets]
    if len(cross_a):
        i, j = int(cross_a[0]), int(cross_b[0])
        p = shapely.intersection(lines[i], lines[j])
        x, y = shapely.get_coordinates(p)[0]
        raise InvalidPattern(
            f"edges {i} and {j} cross at ({x:g}, {y:g}) without a shared vertex "
            f"({len(cross_a)} such pair{'s' if len(cross_a) > 1 else ''})",
            edges=(i, j),
        )


def _check_overlaps_at_vertices(coords: NDArray, edges: NDArray) -> None:
    """Raise if two edges leave a vertex in the same direction (collinear, overlapping).

    In the counter-clockwise fans (:func:`vertex_fans`) such a pair is a zero
    sector, or one of a full turn where the sort put the two apart across
    ``+-pi``; a vertex with a single edge has the only legitimate full turn.
    """
    fans = vertex_fans(coords, edges)
    degree = np.diff(fans.offsets)
    origin = np.repeat(np.arange(len(coords)), degree)
    tol = 1e-12
    bad = np.flatnonzero((fans.sector_angles < tol) | ((fans.sector_angles > 2 * np.pi - tol) & (degree[origin] > 1)))
    if len(bad):
        k = int(bad[0])
        last = fans.offsets[origin[k] + 1] - 1
        e1, e2 = sorted((int(fans.edges[k]), int(fans.edges[k + 1 if k < last else fans.offsets[origin[k]]])))
        raise InvalidPattern(f"edges {e1} and {e2} overlap", edges=(e1, e2))


def _segments_apart(s: NDArray, t: NDArray) -> NDArray[np.bool_]:
    """True where segments ``s[k]`` and ``t[k]`` (K, 2, 2) certainly do not meet.

    One segment lies strictly on one side of the other's line, with every
    orientation determinant clear of its floating-point error bound; False
    means "meets, or too close to call".
    """

    def side(p: NDArray, q: NDArray, r: NDArray) -> NDArray[np.int8]:
        ux, uy = q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]
        vx, vy = r[:, 0] - p[:, 0], r[:, 1] - p[:, 1]
        det = ux * vy - uy * vx
        bound = 1e-12 * (np.abs(ux * vy) + np.abs(uy * vx)) + 1e-300
        return np.where(det > bound, 1, np.where(det < -bound, -1, 0)).astype(np.int8)

    s0, s1, t0, t1 = s[:, 0], s[:, 1], t[:, 0], t[:, 1]
    a0, a1 = side(s0, s1, t0), side(s0, s1, t1)
    b0, b1 = side(t0, t1, s0), side(t0, t1, s1)
    return ((a0 * a1) == 1) | ((b0 * b1) == 1)


def _validate_faces(coords: NDArray, edges: NDArray, faces: NDArray) -> None:
    n_v = len(coords)
    if faces.size == 0:
        return
    valid = faces >= 0
    sizes = valid.sum(axis=1)
    bad = np.flatnonzero(sizes < 3)
    if len(bad):
        raise InvalidPattern(f"faces {index_list(bad)} have fewer than 3 vertices", faces=bad)
    # padding must be trailing
    bad = np.flatnonzero((np.diff(valid.astype(int), axis=1) > 0).any(axis=1))
    if len(bad):
        raise InvalidPattern(f"faces {index_list(bad)} have gaps in their vertex lists", faces=bad)
    bad = np.flatnonzero((faces >= n_v).any(axis=1))
    if len(bad):
        raise InvalidPattern(
            f"faces {index_list(bad)} refer to vertices beyond the {n_v} there are", faces=bad
        )
    area = polygon_signed_areas(coords, faces)
    scale = max(1.0, float(np.ptp(coords, axis=0).max())) ** 2
    bad = np.flatnonzero(area <= 1e-12 * scale)
    if len(bad):
        raise InvalidPattern(
            f"faces {index_list(bad)} are not counter-clockwise (signed area {area[bad[0]]:g})", faces=bad
        )
    face_ids, a, b = face_corners(faces)
    try:
        _edge_ids(edges, n_v, a, b)
    except InvalidPattern as err:
        i = int(np.flatnonzero((a == err.vertices[0]) & (b == err.vertices[1]))[0])
        raise InvalidPattern(
            f"face {int(face_ids[i])} has side {err.vertices[0]}-{err.vertices[1]} that is not an edge",
            faces=(int(face_ids[i]),),
            vertices=err.vertices,
        ) from None


# ------------------------------------------------------------ triangulation
def triangulate_faces(coords: NDArray, faces: Iterable[Sequence[int]]) -> tuple[list[tuple[int, int, int]], list[tuple[int, int]]]:
    """Split polygons into counter-clockwise triangles.

    Returns the triangles and the new diagonals (vertex pairs). Convex faces
    use a fan from their vertex with the shortest total diagonals; others ear
    clipping.
    """
    triangles: list[tuple[int, int, int]] = []
    diagonals: list[tuple[int, int]] = []
    for face in faces:
        face = list(face)
        if len(face) == 3:
            triangles.append(tuple(face))  # type: ignore[arg-type]
            continue
        tris = _fan_if_convex(coords, face)
        if tris is None:
            tris = _ear_clip(coords, face)
        triangles.extend(tris)
        sides = {frozenset(p) for p in zip(face, face[1:] + face[:1])}
        for t in tris:
            for p in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
                if frozenset(p) not in sides:
                    sides.add(frozenset(p))
                    diagonals.append((min(p), max(p)))
    return triangles, diagonals


def _cross(o: NDArray, a: NDArray, b: NDArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _fan_if_convex(coords: NDArray, face: list[int]) -> list[tuple[int, int, int]] | None:
    p = coords[face]
    n = len(face)
    turns = [_cross(p[i - 1], p[i], p[(i + 1) % n]) for i in range(n)]
    if min(turns) <= 0:
        return None
    best = min(
        range(n),
        key=lambda k: sum(np.linalg.norm(p[(k + j) % n] - p[k]) for j in range(2, n - 1)),
    )
    f = face[best:] + face[:best]
    return [(f[0], f[j], f[j + 1]) for j in range(1, n - 1)]


def _ear_clip(coords: NDArray, face: list[int]) -> list[tuple[int, int, int]]:
    remaining = list(face)
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(remaining) > 3 and guard < 10 * len(face) ** 2:
        guard += 1
        n = len(remaining)
        for i in range(n):
            a, b, c = remaining[i - 1], remaining[i], remaining[(i + 1) % n]
            pa, pb, pc = coords[a], coords[b], coords[c]
            if _cross(pa, pb, pc) <= 0:
                continue
            others = [coords[v] for v in remaining if v not in (a, b, c)]
            if any(
                _cross(pa, pb, q) >= 0 and _cross(pb, pc, q) >= 0 and _cross(pc, pa, q) >= 0 for q in others
            ):
                continue
            tris.append((a, b, c))
            del remaining[i]
            break
        else:
            raise InvalidPattern(f"face {face} could not be triangulated (self-intersecting?)", vertices=face)
    tris.append(tuple(remaining))  # type: ignore[arg-type]
    return tris
