"""Volume-trimmed plies: thick panels that fold without colliding at their hinges.

Geometry (Tachi, "Thickening" / "Volume Trim"): the crease pattern is the
hinge layer, of thickness ``h``; plies of thickness ``t`` sit on it. A crease
that folds up to ``rho_max = pi - delta`` closes the side towards which it
folds (the ``+z`` side for a valley, ``-z`` for a mountain, faces counter-
clockwise with the sheet's front at ``+z``). On that side each of its two panels
is cut by the plane through the hinge line that bisects the folded dihedral:
at distance ``d`` from the hinge plane the cut sits back from the crease by::

    w = d cot(delta / 2) = d tan(rho_max / 2)

so the two panels touch, without overlapping, when the fold reaches its
limit. The per-edge setbacks meet at the panel's corners as a weighted
straight-skeleton offset (:mod:`thick_panels.offset`). Distances ``d`` are
measured from the hinge plane, so a ply spans ``d`` in ``[h/2, h/2 + t]``.

Styles:

* :attr:`Style.TAPERED`: one ply on the ``+z`` (valley) side, bevelled by the
  trim planes of its valley creases (mountain creases open that side: no cut).
* :attr:`Style.TWO_PLY`: constant thickness, a ply on each side; the ``+z``
  ply is trimmed only at valley creases, the ``-z`` ply only at mountain
  creases, each with vertical edges set back by the far face's ``w`` (a cut a
  laser can make). A crease that folds both ways is trimmed on both sides.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from fabkit.errors import InfeasibleThickness, InputError
from fabkit.model import CREASE_ASSIGNMENTS, CreasePattern, FoldedState, Motion
from thick_panels.offset import Wavefront, polygon_area, weighted_offset, weighted_offsets
from thick_panels.panels import PanelOutline, extract_panels, panel_transforms

if TYPE_CHECKING:  # pragma: no cover
    import build123d

FLAT_LIMIT = np.pi * (1 - 1e-9)
"""Fold ranges at or beyond this are folded flat: no thickness can be trimmed for them."""

MIN_AREA_FRACTION = 1e-9
"""A far face with less than this share of its panel's area counts as collapsed."""

TOP_COLOR = "#e3b877"
"""Colour of ``+z`` (valley-side) plies: light plywood."""
BOTTOM_COLOR = "#6f93c0"
"""Colour of ``-z`` (mountain-side) plies."""


class Style(str, enum.Enum):
    """How plies are laid on the hinge layer."""

    TAPERED = "tapered"
    TWO_PLY = "two-ply"


class Side(str, enum.Enum):
    """Which side of the hinge layer a ply is on: ``top`` is ``+z``, the valley side."""

    TOP = "top"
    BOTTOM = "bottom"

    @property
    def sign(self) -> int:
        return 1 if self is Side.TOP else -1


# ------------------------------------------------------------- fold ranges
def fold_ranges(cp: CreasePattern, fold_range: Any = None) -> NDArray[np.float64]:
    """Largest valley and mountain fold of every edge, ``(E, 2)`` radians ``>= 0``.

    Column 0 is the largest positive (valley) angle, column 1 the largest
    negative (mountain) angle in absolute value. Only creases (``M V U``) are
    kept; other edges get 0.

    Args:
        fold_range: ``None`` for the pattern's target angles; a
            :class:`Motion` (all its states), a :class:`FoldedState`; or signed
            angles in radians, ``(E,)`` or ``(N, E)``.
    """
    if fold_range is None:
        angles = np.asarray(cp.edges_foldAngle)[None]
    elif isinstance(fold_range, Motion):
        angles = np.asarray(fold_range.edges_foldAngle)
    elif isinstance(fold_range, FoldedState):
        angles = np.asarray(fold_range.edges_foldAngle)[None]
    else:
        angles = np.atleast_2d(np.asarray(fold_range, dtype=np.float64))
    if angles.ndim != 2 or angles.shape[1] != cp.num_edges:
        raise InputError(f"fold range has shape {angles.shape}; need ({cp.num_edges},) angles, one per edge")
    if not np.isfinite(angles).all() or (np.abs(angles) > np.pi * (1 + 1e-12)).any():
        raise InputError("fold range angles must be finite radians in [-pi, pi]")
    crease = np.isin(cp.edges_assignment, list(CREASE_ASSIGNMENTS))
    valley = np.where(crease, np.maximum(angles.max(axis=0, initial=0.0), 0.0), 0.0)
    mountain = np.where(crease, np.maximum(-angles.min(axis=0, initial=0.0), 0.0), 0.0)
    return np.column_stack([valley, mountain])


def trim_speeds(ranges: NDArray[np.float64]) -> NDArray[np.float64]:
    """Setback per unit depth ``tan(rho_max / 2) = cot(delta / 2)`` (E, 2) of fold ranges (E, 2)."""
    return np.tan(np.minimum(ranges, FLAT_LIMIT) / 2.0)


# -------------------------------------------------------------------- plies
@dataclass(frozen=True, eq=False)
class Ply:
    """One ply of one panel, in the flat sheet's frame (mm).

    Attributes:
        panel: panel index.
        side: which side of the hinge layer.
        polygon: (n, 2) the panel outline.
        speeds: (n,) setback per unit depth of each outline side.
        depths: ``(near, far)`` distances of its faces from the hinge plane.
        wavefront: the weighted offset of the outline down to ``far``.
        vertical: True for vertical sides set back by the far face (two-ply).
    """

    panel: int
    side: Side
    polygon: NDArray[np.float64]
    speeds: NDArray[np.float64]
    depths: tuple[float, float]
    wavefront: Wavefront
    vertical: bool

    @property
    def label(self) -> str:
        from thick_panels.panels import panel_label

        return f"{panel_label(self.panel)}-{self.side.value}"

    @property
    def setbacks(self) -> NDArray[np.float64]:
        """Far-face setback (n,) of each outline side, mm."""
        return self.speeds * self.depths[1]

    @property
    def convex(self) -> bool:
        p = self.polygon
        d = np.roll(p, -1, axis=0) - p
        return bool((np.cross(np.roll(d, 1, axis=0), d) >= -1e-12 * np.abs(d).max() ** 2).all())

    @cached_property
    def pieces(self) -> list[tuple[NDArray[np.float64], list[list[int]]]]:
        """Closed polyhedra ``(vertices (V, 3), faces)`` whose union is the ply.

        One per wavefront polygon per layer (usually one in all); faces are
        vertex loops, counter-clockwise seen from outside.
        """
        near, far = self.depths
        sign = self.side.sign
        out = []
        if self.vertical:
            for poly in self.wavefront.polygons(far):
                out.append(_prism(poly, poly, sign * near, sign * far))
            return [p for p in out if p is not None]
        lines = self.wavefront.lines
        for layer in self.wavefront.slabs(near, far):
            for cycle in layer.cycles:
                piece = _prism(lines.vertices(cycle, layer.start), lines.vertices(cycle, layer.stop),
                               sign * layer.start, sign * layer.stop)
                if piece is not None:
                    out.append(piece)
        return out

    @cached_property
    def volume(self) -> float:
        """Exact volume, mm^3 (area is piecewise quadratic in depth: Simpson per layer)."""
        near, far = self.depths
        if self.vertical:
            return (far - near) * self.wavefront.area(far)
        return self.wavefront.volume(near, far)

    @cached_property
    def mesh(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Triangle mesh ``(vertices (V, 3), triangles (T, 3))`` of all pieces, outward."""
        verts, tris, base = [], [], 0
        for v, faces in self.pieces:
            verts.append(v)
            for f in faces:
                tris.extend((base + f[0], base + f[i], base + f[i + 1]) for i in range(1, len(f) - 1))
            base += len(v)
        return np.vstack(verts), np.asarray(tris, dtype=np.int64)


def _prism(bottom: NDArray, top: NDArray, z0: float, z1: float) -> tuple[NDArray, list[list[int]]] | None:
    """Polyhedron between two polygons (m, 2) with corresponding vertices at heights z0, z1.

    Coincident corresponding vertices (edges that vanish at an event depth)
    are merged; degenerate faces are dropped. Returns None for a flat piece.
    """
    m = len(bottom)
    if abs(z1 - z0) <= 0:
        return None
    verts = np.vstack([np.column_stack([bottom, np.full(m, z0)]), np.column_stack([top, np.full(m, z1)])])
    scale = max(float(np.ptp(verts[:, :2], axis=0).max()), 1e-300)
    ids = np.arange(2 * m)
    merged = False
    # merge consecutive coincident vertices within each ring
    for start in (0, m):
        ring = verts[start : start + m]
        step = np.concatenate((ring[1:], ring[:1])) - ring
        for k in np.flatnonzero(np.einsum("ij,ij->i", step, step) <= (1e-9 * scale) ** 2).tolist():
            a, b = start + k, start + (k + 1) % m
            ids[ids == ids[b]] = ids[a]
            merged = True
    up = z1 > z0
    faces = []
    lo = list(range(m))
    hi = list(range(m, 2 * m))
    bottom_face = lo[::-1] if up else lo
    top_face = hi if up else hi[::-1]
    sides = [[i, (i + 1) % m, m + (i + 1) % m, m + i] for i in range(m)]
    if not up:
        sides = [s[::-1] for s in sides]
    if not merged:  # every vertex its own: the loops as they are
        return verts, [bottom_face, top_face] + sides
    for f in [bottom_face, top_face] + sides:
        loop = [int(ids[v]) for v in f]
        loop = [v for i, v in enumerate(loop) if v != loop[i - 1]]
        if len(loop) >= 3:
            faces.append(loop)
    if len(faces) < 4:
        return None
    used = sorted({v for f in faces for v in f})
    remap = {v: i for i, v in enumerate(used)}
    return verts[used], [[remap[v] for v in f] for f in faces]


# --------------------------------------------------------------- panel set
@dataclass(frozen=True, eq=False)
class PanelSet:
    """Thick, volume-trimmed panels of a crease pattern.

    Attributes:
        crease_pattern: the hinge layer.
        thickness: ply thickness ``t``, mm.
        hinge: hinge-layer thickness ``h``, mm.
        style: how plies are laid.
        fold_ranges: (E, 2) largest valley / mountain fold of each edge, radians.
        panels: the outlines.
        plies: every ply, ordered by panel then side (top first).
    """

    crease_pattern: CreasePattern
    thickness: float
    hinge: float
    style: Style
    fold_ranges: NDArray[np.float64]
    panels: tuple[PanelOutline, ...]
    plies: tuple[Ply, ...]

    @property
    def ply_panels(self) -> NDArray[np.int64]:
        """Panel index (Q,) of every ply."""
        return np.array([p.panel for p in self.plies], dtype=np.int64)

    def volumes(self) -> NDArray[np.float64]:
        """Exact ply volumes (Q,), mm^3."""
        return np.array([p.volume for p in self.plies])

    def placements(self, state: FoldedState | None = None) -> tuple[NDArray, NDArray]:
        """Rigid transforms ``(R (P, 3, 3), t (P, 3))`` of the panels into ``state`` (identity if None)."""
        if state is None:
            n = len(self.panels)
            return np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), np.zeros((n, 3))
        if state.crease_pattern.num_vertices != self.crease_pattern.num_vertices:
            raise InputError(
                f"state has {state.crease_pattern.num_vertices} vertices; the panels' pattern has "
                f"{self.crease_pattern.num_vertices}"
            )
        return panel_transforms(self.panels, state)

    def solids(self) -> list["build123d.Solid"]:
        """Every ply as a labelled, coloured build123d Solid in the flat frame."""
        from thick_panels.brep import ply_solids

        return ply_solids(self)

    def assembly(self, state: FoldedState | None = None) -> "build123d.Compound":
        """The plies placed in ``state`` as a build123d Compound with one child per ply."""
        from thick_panels.brep import assembly

        return assembly(self, state)

    def to_cadquery(self, state: FoldedState | None = None) -> Any:
        """The plies placed in ``state`` as a ``cadquery.Assembly`` (needs the [cadquery] extra)."""
        from thick_panels.brep import to_cadquery

        return to_cadquery(self, state)


def build_panels(
    cp: CreasePattern,
    thickness: float,
    *,
    style: Style | str = Style.TWO_PLY,
    hinge: float = 0.0,
    fold_range: Any = None,
) -> PanelSet:
    """Thick panels of a crease pattern, volume-trimmed for a fold range.

    Args:
        cp: the crease pattern (hinge layer), mm.
        thickness: ply thickness ``t``, mm (> 0).
        style: :class:`Style` or its value (``"tapered"``, ``"two-ply"``).
        hinge: hinge-layer thickness ``h``, mm (>= 0).
        fold_range: how far each crease folds (see :func:`fold_ranges`):
            ``None`` (target angles), a Motion, a FoldedState, or signed
            angles (E,) / (N, E) in radians.

    Raises:
        InfeasibleThickness: a ply whose trimmed far face collapses (or, for
            two-ply, falls apart), naming the panel, the crease with the
            largest setback, and the largest thickness that works.
        InputError: bad thickness, hinge, style or fold range.
    """
    style = _style(style)
    thickness = _positive("thickness", thickness)
    if not np.isfinite(hinge) or hinge < 0:
        raise InputError(f"hinge thickness must be finite and >= 0, got {hinge:g}")
    ranges = fold_ranges(cp, fold_range)
    panels = extract_panels(cp)
    speeds = trim_speeds(ranges)
    near, far = hinge / 2.0, hinge / 2.0 + thickness
    sides = (Side.TOP,) if style is Style.TAPERED else (Side.TOP, Side.BOTTOM)
    columns = [0 if side is Side.TOP else 1 for side in sides]
    # one-layer wavefronts (convex panels without events) of every ply at once; the rest one by one
    fast = weighted_offsets([p.polygon for p in panels for _ in columns],
                            [speeds[p.edges, c] for p in panels for c in columns], far)
    plies = []
    for n, panel in enumerate(panels):
        for m, side in enumerate(sides):
            column = columns[m]
            k = speeds[panel.edges, column]
            _check_flat_folds(cp, panel, ranges[panel.edges, column], side)
            wave = fast[n * len(sides) + m] or weighted_offset(panel.polygon, k, far)
            ply = Ply(panel.index, side, panel.polygon, k, (near, far), wave, style is Style.TWO_PLY)
            _check_feasible(ply, panel, ranges[panel.edges, column], thickness, hinge)
            plies.append(ply)
    return PanelSet(cp, float(thickness), float(hinge), style, ranges, panels, tuple(plies))


def _style(style: Style | str) -> Style:
    try:
        return Style(style)
    except ValueError:
        raise InputError(f"unknown panel style {style!r}; use {', '.join(s.value for s in Style)}") from None


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a positive number of mm, got {value:g}")
    return value


def _check_flat_folds(cp: CreasePattern, panel: PanelOutline, rho: NDArray, side: Side) -> None:
    flat = np.flatnonzero(rho >= FLAT_LIMIT)
    if len(flat):
        e = int(panel.edges[flat[0]])
        raise InfeasibleThickness(
            f"panel {panel.label}: crease {e} folds to {np.degrees(rho[flat[0]]):.1f} deg ({side.value} side "
            "closes flat); thick panels need delta = 180 - fold > 0: fold to less than 100%, or give a fold range",
            panel=panel.label,
            crease=e,
            max_thickness=0.0,
        )


def _check_feasible(ply: Ply, panel: PanelOutline, rho: NDArray, thickness: float, hinge: float) -> None:
    """Raise InfeasibleThickness where the far face collapses (or splits, for vertical sides)."""
    near, far = ply.depths
    wave = ply.wavefront
    area = abs(polygon_area(panel.polygon))
    limit = None
    reason = ""
    far_face = [] if wave.collapse <= far else wave.polygons(far)
    if wave.collapse <= far:
        limit = wave.collapse - near  # the depth at which the wavefront vanishes, exact
        reason = "its trimmed far face vanishes"
    elif sum(polygon_area(p) for p in far_face) <= MIN_AREA_FRACTION * area:
        limit = _largest_depth(wave, lambda d: wave.area(d) > MIN_AREA_FRACTION * area, far) - near
        reason = "its trimmed far face vanishes"
    elif ply.vertical and len(far_face) > 1:
        limit = _largest_depth(wave, lambda d: len(wave.polygons(d)) <= 1, far) - near
        reason = "its trimmed far face falls apart"
    if limit is None:
        return
    j = int(np.argmax(ply.speeds))
    crease = int(panel.edges[j])
    delta = np.degrees(np.pi - rho[j])
    raise InfeasibleThickness(
        f"panel {panel.label} ({ply.side.value} ply) is too small for thickness {thickness:g} mm"
        + (f" on a {hinge:g} mm hinge" if hinge else "")
        + f": {reason}; crease {crease} folds to {np.degrees(rho[j]):.1f} deg (delta {delta:.1f} deg, "
        f"setback {ply.speeds[j]:.3g} x depth); largest thickness that works: {max(limit, 0.0):.4g} mm",
        panel=panel.label,
        crease=crease,
        max_thickness=max(float(limit), 0.0),
    )


def _largest_depth(wave: Wavefront, ok, hi: float, iterations: int = 60) -> float:
    """Largest depth in [0, hi] where ``ok`` holds, by bisection (ok(0) holds)."""
    lo = 0.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def ply_transforms(panel_set: PanelSet, state: FoldedState | None) -> tuple[NDArray, NDArray]:
    """Rigid transforms ``(R (Q, 3, 3), t (Q, 3))`` of every ply into ``state``."""
    rot, trans = panel_set.placements(state)
    idx = panel_set.ply_panels
    return rot[idx], trans[idx]


def placed_vertices(panel_set: PanelSet, state: FoldedState | None, plies: Sequence[int] | None = None):
    """Mesh vertices of plies moved into ``state``: list of (V_i, 3) arrays."""
    rot, trans = ply_transforms(panel_set, state)
    which = range(len(panel_set.plies)) if plies is None else plies
    return [panel_set.plies[i].mesh[0] @ rot[i].T + trans[i] for i in which]
