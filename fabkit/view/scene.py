"""What ``fabkit view`` shows, as plain arrays (no viewer library here).

A :class:`ViewMotion` is a motion ready to scrub: its states sorted by
percent, starting at the flat sheet, with per-face strain where the states
carry it. :func:`state_at` interpolates between the two frames around a
percent. The other functions turn a state into what the scene draws: the
folded sheet's triangles, crease segments coloured as :mod:`fabkit.render`
colours them (mountain red, valley blue), strain colours, and the thick
panels' ply meshes placed in the state (built lazily, once, by
:class:`PanelMeshes`).

Lengths are the pattern's units (mm); the viewer scales the whole scene by
:func:`scene_scale` so that the sheet is about two units across.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InputError
from fabkit.model import CreasePattern, FoldedState, Motion, fold_percent

STRAIN_STOPS = np.array([[59, 76, 192], [221, 221, 221], [180, 4, 38]], dtype=np.float64)
"""Matplotlib's ``coolwarm`` at 0, 1/2 and 1 (RGB 0-255): blue no strain, red the largest (as render.py)."""
STRAIN_BINS = 8
"""Strain colours are drawn as this many meshes, one per colour step."""
SHEET_RGB = (242, 220, 174)
"""The sheet's front colour, :data:`fabkit.render.FRONT_COLOR`."""
COLLISION_RGB = (230, 20, 20)


def hex_rgb(color: str) -> tuple[int, int, int]:
    """``"#d62728"`` -> ``(214, 39, 40)``."""
    c = color.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16)


# ------------------------------------------------------------------ motion
@dataclass(frozen=True, eq=False)
class ViewMotion:
    """A motion to scrub through.

    Attributes:
        crease_pattern: the flat sheet.
        coords: (N, V, 3) vertex positions of each frame, pattern units.
        angles: (N, E) fold angles of each frame, radians.
        percents: (N,) strictly increasing, the first 0 (the flat sheet).
        strain: (N, F) per-face strain of each frame, or None where the motion carries none.
        model: what folded it (``rigid``, ``compliant``, ``file``, ...), for the caption.
    """

    crease_pattern: CreasePattern
    coords: NDArray[np.float64]
    angles: NDArray[np.float64]
    percents: NDArray[np.float64]
    strain: NDArray[np.float64] | None = None
    model: str = "file"

    @property
    def max_percent(self) -> float:
        return float(self.percents[-1])

    def motion(self, upto: float | None = None) -> Motion:
        """The frames (up to ``upto`` percent, with the state there) as a :class:`Motion`."""
        if upto is None or upto >= self.max_percent:
            return Motion(self.crease_pattern, self.coords, self.angles, self.percents)
        keep = int(np.searchsorted(self.percents, upto, side="left"))
        state = state_at(self, upto)
        return Motion(
            self.crease_pattern,
            np.concatenate([self.coords[:keep], state.vertices_coords[None]]),
            np.concatenate([self.angles[:keep], state.edges_foldAngle[None]]),
            np.append(self.percents[:keep], upto),
        )


def view_motion(
    source: CreasePattern | Motion | FoldedState, *, strain: NDArray | None = None, model: str = "file"
) -> ViewMotion:
    """A :class:`ViewMotion` of a motion (or one state, or the flat pattern alone).

    Frames are sorted by percent (percents from the fold angles against the
    targets where a frame has none), duplicates dropped, and the flat sheet
    put first when the motion does not start there. ``strain`` (N, F) belongs
    to the motion's frames; a :class:`fabkit.compliant.CompliantMotion`
    carries its own.
    """
    if isinstance(source, CreasePattern):
        source = Motion.from_states([FoldedState.flat(source)])
    elif isinstance(source, FoldedState):
        source = Motion.from_states([source])
    cp = source.crease_pattern
    coords = np.asarray(source.vertices_coords, dtype=np.float64)
    angles = np.asarray(source.edges_foldAngle, dtype=np.float64)
    percents = np.asarray(source.percents, dtype=np.float64).copy()
    if strain is None:
        strain = getattr(source, "faces_strain", None)
    strain = None if strain is None else np.asarray(strain, dtype=np.float64)
    if strain is not None and (strain.shape != (len(percents), cp.num_faces) or not strain.any()):
        strain = None
    missing = ~np.isfinite(percents)
    if missing.any():
        percents[missing] = fold_percent(angles[missing], cp.edges_foldAngle)
    percents = np.nan_to_num(percents, nan=0.0)
    order = np.argsort(percents, kind="stable")
    percents, coords, angles = percents[order], coords[order], angles[order]
    strain = None if strain is None else strain[order]
    keep = np.append(np.diff(percents) > 1e-9, True)  # the last of equal percents
    percents, coords, angles = percents[keep], coords[keep], angles[keep]
    strain = None if strain is None else strain[keep]
    if percents[0] > 1e-9:
        flat = FoldedState.flat(cp)
        percents = np.append(0.0, percents)
        coords = np.concatenate([flat.vertices_coords[None], coords])
        angles = np.concatenate([np.zeros((1, cp.num_edges)), angles])
        strain = None if strain is None else np.concatenate([np.zeros((1, cp.num_faces)), strain])
    else:
        percents[0] = 0.0
    return ViewMotion(cp, coords, angles, percents, strain, model)


def file_strain(data: Mapping[str, Any], motion: Motion) -> NDArray[np.float64] | None:
    """Per-face strain (N, F) of a motion read from the FOLD object ``data``, or None.

    Each frame's ``fabkit:faces_strain`` is matched to the state with the same
    ``fabkit:percent`` (fabkit writes both on every frame of a compliant fold).
    """
    from fabkit.io.fold import STRAIN_KEY, frame_count, resolve_frame

    cp = motion.crease_pattern
    by_percent: dict[float, NDArray] = {}
    for i in range(frame_count(data)):
        frame = resolve_frame(data, i) if i else data
        values, percent = frame.get(STRAIN_KEY), frame.get("fabkit:percent")
        if isinstance(values, list) and len(values) == cp.num_faces and isinstance(percent, (int, float)):
            by_percent[round(float(percent), 9)] = np.asarray(values, dtype=np.float64)
    if not by_percent:
        return None
    rows = [by_percent.get(round(float(p), 9)) if np.isfinite(p) else None for p in motion.percents]
    if all(r is None for r in rows):
        return None
    return np.stack([np.zeros(cp.num_faces) if r is None else r for r in rows])


def bracket(percents: NDArray[np.float64], percent: float) -> tuple[int, int, float]:
    """Frames ``(i, j)`` around ``percent`` and the weight ``w`` of ``j`` (clamped to the ends)."""
    p = float(np.clip(percent, percents[0], percents[-1]))
    j = int(np.searchsorted(percents, p, side="left"))
    if j == 0:
        return 0, 0, 0.0
    i = j - 1
    span = percents[j] - percents[i]
    return i, j, float((p - percents[i]) / span) if span > 0 else 1.0


def state_at(vm: ViewMotion, percent: float) -> FoldedState:
    """The state at ``percent``: vertex positions and fold angles interpolated linearly between frames."""
    i, j, w = bracket(vm.percents, percent)
    coords = (1 - w) * vm.coords[i] + w * vm.coords[j]
    angles = (1 - w) * vm.angles[i] + w * vm.angles[j]
    p = float(np.clip(percent, 0.0, vm.max_percent))
    return FoldedState(vm.crease_pattern, coords, angles, p)


def strain_at(vm: ViewMotion, percent: float) -> NDArray[np.float64] | None:
    """Per-face strain (F,) at ``percent`` (interpolated), or None."""
    if vm.strain is None:
        return None
    i, j, w = bracket(vm.percents, percent)
    return (1 - w) * vm.strain[i] + w * vm.strain[j]


# ------------------------------------------------------------------- sheet
def scene_scale(cp: CreasePattern) -> float:
    """Factor that makes the flat sheet's diagonal 2 scene units."""
    extent = np.ptp(cp.vertices_coords, axis=0)
    return 2.0 / max(float(np.hypot(*extent)), 1e-12)


@dataclass(frozen=True, eq=False)
class SheetLayout:
    """Where things go: the folded state centred on the origin, the crease pattern beside it (-x).

    Attributes:
        scale: scene units per pattern unit.
        centre: (3,) pattern point put at the origin.
        pattern_offset: (3,) scene offset of the flat crease pattern.
    """

    scale: float
    centre: NDArray[np.float64]
    pattern_offset: NDArray[np.float64]

    def place(self, coords: NDArray[np.float64]) -> NDArray[np.float32]:
        """Folded positions (V, 3) pattern units -> scene units."""
        return ((coords - self.centre) * self.scale).astype(np.float32)

    def place_pattern(self, cp: CreasePattern) -> NDArray[np.float32]:
        """The flat sheet (V, 3) in scene units, beside the folded one."""
        flat = np.column_stack([cp.vertices_coords, np.zeros(cp.num_vertices)])
        return (self.place(flat) + self.pattern_offset).astype(np.float32)


def sheet_layout(vm: ViewMotion) -> SheetLayout:
    """Layout of a motion: the folded states' common centre at the origin, the pattern to its left."""
    cp = vm.crease_pattern
    scale = scene_scale(cp)
    lo, hi = vm.coords.min(axis=(0, 1)), vm.coords.max(axis=(0, 1))
    centre = 0.5 * (lo + hi)
    width = (hi[0] - lo[0]) * scale
    flat_lo, flat_hi = cp.vertices_coords.min(axis=0), cp.vertices_coords.max(axis=0)
    flat_mid = np.array([0.5 * (flat_lo[0] + flat_hi[0]), 0.5 * (flat_lo[1] + flat_hi[1]), centre[2]])
    gap = 0.25 * 2.0
    dx = -(0.5 * width + gap + 0.5 * (flat_hi[0] - flat_lo[0]) * scale)
    shift = (flat_mid - centre) * scale * np.array([1.0, 1.0, 0.0])
    offset = np.array([dx, 0.0, -(hi[2] - lo[2]) * scale * 0.5]) - shift
    return SheetLayout(scale, centre, offset)


@dataclass(frozen=True, eq=False)
class SheetMesh:
    """The sheet's triangles and creases, fixed over the motion.

    Attributes:
        triangles: (T, 3) vertex indices (faces triangulated in the flat sheet).
        triangle_faces: (T,) the face of each triangle.
        segments: (S, 2) vertex pairs of the drawn edges (all but F edges).
        segment_rgb: (S, 3) uint8 colour of each.
    """

    triangles: NDArray[np.int64]
    triangle_faces: NDArray[np.int64]
    segments: NDArray[np.int64]
    segment_rgb: NDArray[np.uint8]


def sheet_mesh(cp: CreasePattern) -> SheetMesh:
    """Triangles of the sheet and its edges coloured by assignment (F edges left out)."""
    from fabkit.io.mesh import mesh_arrays
    from fabkit.render import FOLDED_EDGE_COLORS

    _, triangles = mesh_arrays(cp)
    sizes = np.asarray(cp.faces_sizes)
    faces = np.repeat(np.arange(cp.num_faces), np.maximum(sizes - 2, 0))
    if len(faces) != len(triangles):  # non-convex faces: find each triangle's face by its vertices
        faces = _triangle_faces(cp, triangles)
    assignment = np.asarray(cp.edges_assignment).astype(str)
    drawn = np.flatnonzero(assignment != "F")
    rgb = [hex_rgb(FOLDED_EDGE_COLORS.get(a, "#3b3226")) for a in assignment[drawn]]
    colors = np.array(rgb, dtype=np.uint8)
    return SheetMesh(triangles, faces, np.asarray(cp.edges_vertices)[drawn], colors.reshape(-1, 3))


def _triangle_faces(cp: CreasePattern, triangles: NDArray[np.int64]) -> NDArray[np.int64]:
    """The face (T,) of each triangle: the face holding its centroid in the flat sheet."""
    from matplotlib.path import Path as MplPath

    xy = cp.vertices_coords
    centroids = xy[triangles].mean(axis=1)
    out = np.zeros(len(triangles), dtype=np.int64)
    for f, face in enumerate(cp.faces_list):
        out[MplPath(xy[face]).contains_points(centroids)] = f
    return out


def strain_bins(strain: NDArray[np.float64] | None, scale: float | None = None) -> NDArray[np.int64]:
    """Colour step (F,) in [0, STRAIN_BINS) of each face's strain relative to ``scale`` (default its max)."""
    if strain is None:
        return np.zeros(0, dtype=np.int64)
    top = float(np.max(strain, initial=0.0)) if scale is None else float(scale)
    if top <= 0:
        return np.zeros(len(strain), dtype=np.int64)
    return np.clip((strain / top * STRAIN_BINS).astype(np.int64), 0, STRAIN_BINS - 1)


def strain_rgb(step: int) -> tuple[int, int, int]:
    """The colour of strain step ``step`` (its middle on the coolwarm ramp)."""
    t = (step + 0.5) / STRAIN_BINS * 2.0
    k = min(int(t), 1)
    rgb = STRAIN_STOPS[k] + (t - k) * (STRAIN_STOPS[k + 1] - STRAIN_STOPS[k])
    return int(rgb[0]), int(rgb[1]), int(rgb[2])


# ------------------------------------------------------------ thick panels
@dataclass(frozen=True, eq=False)
class PanelMeshes:
    """Every ply of a :class:`thick_panels.PanelSet` as one stacked triangle mesh.

    Attributes:
        panel_set: the plies.
        vertices: (W, 3) ply vertices in the flat frame, mm.
        triangles: (T, 3) into ``vertices``.
        vertex_ply: (W,) ply of each vertex.
        triangle_ply: (T,) ply of each triangle.
        top: (Q,) True for plies on the top side.
    """

    panel_set: Any
    vertices: NDArray[np.float64]
    triangles: NDArray[np.int64]
    vertex_ply: NDArray[np.int64]
    triangle_ply: NDArray[np.int64]
    top: NDArray[np.bool_]
    _panel_of_vertex: NDArray[np.int64] = field(repr=False, default=None)  # type: ignore[assignment]

    def placed(self, state: FoldedState) -> NDArray[np.float64]:
        """Ply vertices (W, 3) moved into ``state`` (each panel's best rigid placement)."""
        from thick_panels.panels import panel_tolerance, panel_transforms

        with panel_tolerance(np.inf):  # an interpolated state is rigid only to first order
            rot, trans = panel_transforms(self.panel_set.panels, state)
        p = self._panel_of_vertex
        return np.einsum("wij,wj->wi", rot[p], self.vertices) + trans[p]

    def groups(self, red: Sequence[int] = ()) -> list[tuple[str, NDArray[np.int64], NDArray[np.int64]]]:
        """Meshes to draw: ``(name, vertex ids (W_g,), triangles (T_g, 3) into them)`` for the
        top plies, the bottom plies and the plies in ``red`` (collisions), each non-empty."""
        red_mask = np.zeros(len(self.top), dtype=bool)
        red_mask[list(red)] = True
        out = []
        sets = (("top", self.top & ~red_mask), ("bottom", ~self.top & ~red_mask), ("collision", red_mask))
        for name, plies in sets:
            tri = self.triangles[plies[self.triangle_ply]]
            if not len(tri):
                continue
            ids, inverse = np.unique(tri, return_inverse=True)
            out.append((name, ids, inverse.reshape(-1, 3)))
        return out


def panel_meshes(panel_set: Any) -> PanelMeshes:
    """Stack the plies' meshes (:attr:`thick_panels.Ply.mesh`) of a panel set."""
    verts, tris, vply, tply = [], [], [], []
    base = 0
    for q, ply in enumerate(panel_set.plies):
        v, t = ply.mesh
        verts.append(v)
        tris.append(t + base)
        vply.append(np.full(len(v), q))
        tply.append(np.full(len(t), q))
        base += len(v)
    if not verts:
        raise InputError("the pattern has no panels to thicken")
    vertex_ply = np.concatenate(vply)
    top = np.array([ply.side.value == "top" for ply in panel_set.plies])
    return PanelMeshes(
        panel_set, np.vstack(verts), np.vstack(tris), vertex_ply, np.concatenate(tply), top,
        panel_set.ply_panels[vertex_ply],
    )
