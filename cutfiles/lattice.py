"""Lattice nesting of repeated parts: congruence classes, pairs, lattices of units.

A Miura-ori's 1,000 plies are a handful of shapes; placed one by one,
bottom-left, they leave the waste of a random packing. Here the parts that
are congruent (a rotation and a translation apart, no mirror: a ply's face
matters) are found, and each class is packed as a lattice:

1. **Congruence** (:func:`congruence_classes`): two outlines with the same
   vertex count are matched over every cyclic shift by the best rotation
   (2-D Procrustes, no reflection); they are one shape when every vertex
   lands within ``tol`` mm. The class's largest deviation ``delta`` is
   kept: the lattice footprint is grown by it, so that every member, which
   lies within ``delta`` of the representative, keeps the spacing.
2. **Units**: the representative alone, or with its half-turned copy
   touching it (the pair whose convex hull is smallest, over the vertices of
   their no-fit polygon): a triangle or a trapezoid pairs into a
   parallelogram, which tiles. Centrally symmetric shapes skip the pair.
3. **Lattice of units** (:func:`unit_lattices`): at each of a few
   orientations (the unit's hull edges along x or y, quarter turns), the
   row vector ``v1 = (L, 0)`` is the first contact of the unit sliding along
   x against itself (exactly, on the convex pieces of its no-fit polygon
   ``NFP(W, W)``); the row offset ``v2`` is the lowest point above the x-axis
   outside the union of ``NFP(W, W) + k v1`` (GEOS), checked exactly at every
   lattice point within reach. Rows may also be stacked a full unit height
   apart, each starting at the sheet's edge (any shift is then free).
   The lattice giving the most parts on a sheet wins.
4. **Used sheets** (:func:`anchored_positions`, :func:`corner_boxes`): on a
   sheet that is partly used, a lattice is tried flush with each corner of
   each free region's box, shifted within a cell, and flush with the corners
   of the region's outline (the rows beside a part placed first start at its
   edge), so that strips are filled from their edges.

Every position is checked exactly (plain arithmetic on convex no-fit
polygons, no GEOS) against the lattice itself and against what is already
on the sheet; the caller (:mod:`cutfiles.nesting`) does the placing.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np
import shapely
from numpy.typing import NDArray

from cutfiles.geometry import SNAP_GRID, ring, rotation, shape_key, signed_area

CONGRUENCE_TOL = 0.01
"""Largest vertex deviation (mm) between two outlines taken as one shape (a twentieth of a laser's kerf)."""

LATTICE_MIN = 8
"""Smallest congruence class packed as a lattice; smaller ones are nested one by one."""

_TOL = 1e-7  # mm, as in nesting: touching is allowed, overlap beyond this is not
_MAX_EDGE_DIRECTIONS = 6


@dataclass(frozen=True)
class Congruence:
    """A class of congruent outlines: member = R(angle) @ representative + offset, within ``deviation``.

    Attributes:
        members: (K,) indices of the outlines, the representative first.
        angles: (K,) degrees, counter-clockwise.
        offsets: (K, 2) mm.
        deviation: largest vertex distance of a member from the moved representative, mm.
    """

    members: NDArray[np.int64]
    angles: NDArray[np.float64]
    offsets: NDArray[np.float64]
    deviation: float


def fit_rotation(a: NDArray, b: NDArray) -> tuple[float, NDArray, float]:
    """Best rigid motion (no reflection) of ring ``a`` onto ring ``b`` (both (n, 2)) over cyclic shifts.

    Returns:
        ``(angle deg, offset (2,), largest vertex distance mm)``: ``b ~ R(angle) a + offset``.
    """
    n = len(a)
    shifts = np.array([np.roll(b, -s, axis=0) for s in range(n)])  # (n, n, 2)
    ca, cb = a.mean(axis=0), shifts.mean(axis=1)  # (2,), (n, 2)
    pa, pb = a - ca, shifts - cb[:, None]
    dot = np.einsum("ki,ski->s", pa, pb)
    cross = np.einsum("k,sk->s", pa[:, 0], pb[..., 1]) - np.einsum("k,sk->s", pa[:, 1], pb[..., 0])
    theta = np.arctan2(cross, dot)
    c, s = np.cos(theta), np.sin(theta)
    moved = np.stack([c[:, None] * pa[:, 0] - s[:, None] * pa[:, 1], s[:, None] * pa[:, 0] + c[:, None] * pa[:, 1]],
                     axis=-1)
    err = np.linalg.norm(moved - pb, axis=2).max(axis=1)
    k = int(np.argmin(err))
    angle = float(np.degrees(theta[k]))
    return angle, cb[k] - rotation(angle) @ ca, float(err[k])


def congruence_classes(rings: Sequence[NDArray], tol: float = CONGRUENCE_TOL) -> list[Congruence]:
    """Group outlines (each an (n, 2) CCW ring) into classes congruent within ``tol`` mm.

    Outlines are compared with the representatives of their vertex count whose
    area is within 1 mm^2 bucket of theirs (a shape ``tol`` away changes its area
    by about ``tol`` x perimeter); classes come out in input order of their representatives.
    """
    reps: dict[tuple[int, int], list[int]] = {}
    classes: list[list[tuple[int, float, NDArray, float]]] = []
    rep_of: list[int] = []
    for i, r in enumerate(rings):
        r = np.asarray(r, dtype=np.float64)
        area = signed_area(r)
        key = (len(r), int(np.floor(area)))
        found = None
        for dk in (0, -1, 1):
            for c in reps.get((key[0], key[1] + dk), ()):
                a = np.asarray(rings[rep_of[c]], dtype=np.float64)
                angle, offset, err = fit_rotation(a, r)
                if err <= tol:
                    found = (c, angle, offset, err)
                    break
            if found:
                break
        if found is None:
            reps.setdefault(key, []).append(len(classes))
            rep_of.append(i)
            classes.append([(i, 0.0, np.zeros(2), 0.0)])
        else:
            classes[found[0]].append((i, found[1], found[2], found[3]))
    return [
        Congruence(
            np.array([m[0] for m in members], dtype=np.int64),
            np.array([m[1] for m in members]),
            np.array([m[2] for m in members]).reshape(-1, 2),
            max(m[3] for m in members),
        )
        for members in classes
    ]


# --------------------------------------------------------------- convex NFPs
def _edges(piece: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    from cutfiles.nesting import convex_edges

    return convex_edges(piece)


def nfp_rings(a_pieces: Sequence[NDArray], b_pieces: Sequence[NDArray]) -> NDArray:
    """Convex no-fit polygons ``A_i (+) (-B_j)`` of every pair of convex pieces, as (I*J, W, 2) CCW rings.

    ``B + t`` overlaps ``A`` exactly when ``t`` lies inside one of them.
    """
    from cutfiles.nesting import _stack, no_fit_vertices

    sa, ea, aa = _stack([_edges(p) for p in a_pieces])
    sb, eb, ab = _stack([_edges(-p) for p in b_pieces])
    i, j = np.repeat(np.arange(len(a_pieces)), len(b_pieces)), np.tile(np.arange(len(b_pieces)), len(a_pieces))
    return no_fit_vertices((sa[i], ea[i], aa[i]), (sb[j], eb[j], ab[j]))


def inside_any(points: NDArray, rings: NDArray, tol: float = _TOL) -> NDArray:
    """(P,) whether each point (P, 2) lies inside one of the convex CCW rings (C, W, 2) by more than ``tol``.

    As :func:`cutfiles.nesting.inside_convex`, for every point against every ring (zero edges ignored).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.zeros(len(points), dtype=bool)
    if not len(points) or not len(rings):
        return out
    edges = np.roll(rings, -1, axis=1) - rings  # (C, W, 2)
    length = np.hypot(edges[..., 0], edges[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ux, uy = np.where(length > 0, edges[..., 0] / length, 0.0), np.where(length > 0, edges[..., 1] / length, 0.0)
    # side(p) = ux (py - ry) - uy (px - rx) = ux py - uy px + (uy rx - ux ry); zero edges: +inf
    const = np.where(length > 0, uy * rings[..., 0] - ux * rings[..., 1], np.inf)
    step = max(1, 2_000_000 // max(1, rings.shape[0] * rings.shape[1]))
    for start in range(0, len(points), step):  # bounded memory: P x C x W
        p = points[start : start + step]
        side = ux[None] * p[:, 1, None, None] - uy[None] * p[:, 0, None, None] + const[None]
        out[start : start + len(p)] = (side > tol).all(axis=2).any(axis=1)
    return out


def first_contact_x(rings: NDArray) -> float:
    """Smallest ``L > 0`` with ``(L, 0)`` inside none of the convex rings (C, W, 2) (the origin inside one).

    Each ring cuts the x-axis in an open interval of points inside it by more
    than the tolerance; ``L`` is where the chain of intervals from 0 ends.
    """
    edges = np.roll(rings, -1, axis=1) - rings
    length = np.hypot(edges[..., 0], edges[..., 1])
    ex, ey = edges[..., 0], edges[..., 1]
    px, py = rings[..., 0], rings[..., 1]
    # inside by more than tol: (ex * (0 - py) - ey * (t - px)) / length > tol  <=>  -ey t > c
    c = _TOL * length + ex * py - ey * px
    lo = np.full(len(rings), -np.inf)
    hi = np.full(len(rings), np.inf)
    real = length > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = c / -ey
    up = real & (ey < 0)  # -ey > 0: t > bound
    down = real & (ey > 0)  # t < bound
    lo = np.where(up, bound, -np.inf).max(axis=1, initial=-np.inf)
    hi = np.where(down, bound, np.inf).min(axis=1, initial=np.inf)
    empty = (real & (ey == 0) & (c >= 0)).any(axis=1) | (lo >= hi)
    lo, hi = lo[~empty], hi[~empty]
    x = 0.0
    while True:
        cover = (lo < x) & (hi > x)
        if not cover.any():
            return float(x)
        x = float(hi[cover].max())
        if not np.isfinite(x):  # pragma: no cover - a bounded NFP
            raise ValueError("unbounded no-fit polygon")


# --------------------------------------------------------------- lattices
@dataclass(frozen=True)
class Unit:
    """One or two copies of a footprint, touching: copy k = R(angles[k]) @ footprint + offsets[k].

    Attributes:
        pieces: convex CCW pieces of the copies (grown footprints), unit frame.
        angles: (k,) degrees.
        offsets: (k, 2) mm.
        copy_of_piece: the copy each piece belongs to.
    """

    pieces: tuple[NDArray, ...]
    angles: NDArray[np.float64]
    offsets: NDArray[np.float64]
    copy_of_piece: tuple[int, ...] = ()

    def turned(self, degrees: float) -> "Unit":
        r = rotation(degrees)
        return Unit(tuple(np.ascontiguousarray(p @ r.T) for p in self.pieces), self.angles + degrees,
                    self.offsets @ r.T, self.copy_of_piece)

    @cached_property
    def bounds(self) -> NDArray:
        """(4,) box ``x0 y0 x1 y1`` of the unit's pieces, mm."""
        allp = np.vstack(self.pieces)
        return np.concatenate([allp.min(axis=0), allp.max(axis=0)])

    @cached_property
    def vertices(self) -> NDArray:
        """(V, 2) the pieces' vertices, unique."""
        return np.unique(np.round(np.vstack(self.pieces), 12), axis=0)

    @cached_property
    def area(self) -> float:
        """Area of the unit's footprints, mm^2 (the pieces do not overlap)."""
        return float(sum(abs(signed_area(p)) for p in self.pieces))


@dataclass(frozen=True)
class Lattice:
    """Unit positions on one sheet: ``positions`` (N, 2), in fill order (columns from the left)."""

    unit: Unit
    positions: NDArray[np.float64]
    v1: NDArray[np.float64]
    v2: NDArray[np.float64]
    mode: str  # "lattice" (rows offset by v2) or "rows" (rows a unit height apart, each from the edge)

    @property
    def per_sheet(self) -> int:
        return len(self.positions) * len(self.unit.angles)


def units(pieces: Sequence[NDArray]) -> list[Unit]:
    """The footprint alone, and (unless centrally symmetric) paired with its half-turned copy."""
    single = Unit(tuple(pieces), np.zeros(1), np.zeros((1, 2)), (0,) * len(pieces))
    allp = np.vstack(pieces)
    hull = ring(np.asarray(shapely.convex_hull(shapely.multipoints(allp)).exterior.coords))
    if shape_key(hull) == shape_key(-hull) and len(pieces) == 1:
        return [single]
    turned = [np.ascontiguousarray(-p) for p in pieces]
    rings = nfp_rings(pieces, turned)
    union = shapely.union_all(shapely.polygons(rings), grid_size=SNAP_GRID)
    corners = shapely.get_coordinates(union.boundary)
    cands = np.vstack([corners, (corners[1:] + corners[:-1]) / 2])  # a triangle pairs best mid-edge
    cands = cands[~inside_any(cands, rings)]
    if not len(cands):
        return [single]
    areas = [shapely.convex_hull(shapely.multipoints(np.vstack([allp, -allp + d]))).area for d in cands]
    d = cands[int(np.argmin(areas))]
    pair = Unit(tuple(pieces) + tuple(t + d for t in turned), np.array([0.0, 180.0]), np.array([[0.0, 0.0], d]),
                (0,) * len(pieces) + (1,) * len(pieces))
    return [single, pair]


def _orientations(unit: Unit) -> list[float]:
    """Turns (deg) that put a long hull edge of the unit along x or along y, and the quarter turns."""
    allp = np.vstack(unit.pieces)
    hull = ring(np.asarray(shapely.convex_hull(shapely.multipoints(allp)).exterior.coords))
    e = np.roll(hull, -1, axis=0) - hull
    order = np.argsort(-np.hypot(e[:, 0], e[:, 1]), kind="stable")
    turns = [0.0, 90.0]
    for k in order:
        base = -float(np.degrees(np.arctan2(e[k, 1], e[k, 0])))
        turns += [base % 180.0, (base + 90.0) % 180.0]
        if len(turns) >= 2 + 2 * _MAX_EDGE_DIRECTIONS:
            break
    out: list[float] = []
    for t in turns:
        t = round(t, 9) % 180.0
        if all(abs(t - u) > 1e-7 and abs(abs(t - u) - 180.0) > 1e-7 for u in out):
            out.append(t)
    return out


def _row_vector(rings: NDArray) -> tuple[NDArray, NDArray] | None:
    """Lattice vectors ``(v1, v2)`` of a unit with self no-fit rings ``rings``, or None."""
    length = first_contact_x(rings)
    if not length > 0:
        return None
    v1 = np.array([length, 0.0])
    nb = np.array([rings[..., 0].min(), rings[..., 1].min(), rings[..., 0].max(), rings[..., 1].max()])
    top = nb[3]
    reach = int(np.ceil((nb[2] - nb[0]) / length)) + 2
    polys = shapely.polygons(rings)
    shifted = [shapely.transform(polys, lambda xy, k=k: xy + (k * length, 0.0)) for k in range(-reach, reach + 1)]
    for grid in (None, SNAP_GRID):
        forbidden = shapely.union_all(np.concatenate(shifted), grid_size=grid)
        strip = shapely.box(0.0, 1e-6, length, top + 1.0)
        free = shapely.difference(strip, forbidden, grid_size=grid)
        xy = shapely.get_coordinates(free)
        if not len(xy):
            continue
        xy = xy[np.lexsort((xy[:, 0], np.round(xy[:, 1], 9)))]
        for v2 in xy[:8]:
            if lattice_is_clear(rings, v1, v2):
                return v1, v2
    v2 = np.array([0.0, top])  # rows a unit height apart: always clear
    return v1, v2


def lattice_is_clear(rings: NDArray, v1: NDArray, v2: NDArray) -> bool:
    """Whether no lattice point ``i v1 + j v2`` ((i, j) != 0) lies inside a self no-fit ring (exact)."""
    nb = np.array([rings[..., 0].min(), rings[..., 1].min(), rings[..., 0].max(), rings[..., 1].max()])
    if v2[1] <= 0:
        return False
    jmax = int(np.ceil(nb[3] / v2[1])) + 1
    pts = []
    for j in range(0, jmax + 1):
        x0 = j * v2[0]
        imin = int(np.floor((nb[0] - x0) / v1[0])) - 1
        imax = int(np.ceil((nb[2] - x0) / v1[0])) + 1
        for i in range(imin, imax + 1):
            if j == 0 and i <= 0:
                continue
            pts.append((x0 + i * v1[0], j * v2[1]))
    return not inside_any(np.array(pts), rings).any()


def _positions(unit: Unit, v1: NDArray, v2: NDArray, usable: NDArray, mode: str) -> NDArray:
    """Unit positions (N, 2) whose box lies in ``usable`` (x0 y0 x1 y1), columns from the left."""
    bx0, by0, bx1, by1 = unit.bounds
    ux0, uy0, ux1, uy1 = usable
    lo = np.array([ux0 - bx0, uy0 - by0])
    hi = np.array([ux1 - bx1, uy1 - by1])
    if (hi < lo - _TOL).any():
        return np.zeros((0, 2))
    length = v1[0]
    if mode == "rows":
        pitch = by1 - by0 if v2 is None else v2[1]
        rows = int(np.floor((hi[1] - lo[1]) / pitch + 1e-9)) + 1
        cols = int(np.floor((hi[0] - lo[0]) / length + 1e-9)) + 1
        i, j = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")
        pos = np.column_stack([lo[0] + i.ravel() * length, lo[1] + j.ravel() * pitch])
    else:  # rows offset by v2; the phase along the rows that fits the most
        j = np.arange(int(np.floor((hi[1] - lo[1]) / v2[1] + 1e-9)) + 1)
        phases = np.linspace(0.0, 1.0, 12, endpoint=False)[:, None]
        x = lo[0] + phases * length + j[None] * v2[0]
        first = x - np.floor((x - lo[0] + 1e-9) / length) * length  # the first position at or right of lo
        counts = np.maximum(np.floor((hi[0] - first + 1e-9) / length).astype(np.int64) + 1, 0)
        k = int(np.argmax(counts.sum(axis=1)))
        row = np.repeat(np.arange(len(j)), counts[k])
        step = np.arange(len(row)) - np.repeat(np.cumsum(counts[k]) - counts[k], counts[k])
        pos = np.column_stack([first[k][row] + step * length, lo[1] + j[row] * v2[1]])
    pos = np.clip(pos, lo, np.maximum(hi, lo))
    return pos[np.lexsort((pos[:, 1], np.round(pos[:, 0], 6)))]


def lattice_positions(lattice: Lattice, usable: NDArray) -> NDArray:
    """The lattice's unit positions (N, 2) whose boxes lie in ``usable`` (x0 y0 x1 y1), columns from the left."""
    return _positions(lattice.unit, lattice.v1, lattice.v2, usable, lattice.mode)


def lattice_shifts(lattice: Lattice, steps: tuple[int, int] = (6, 2)) -> NDArray:
    """Shifts (S, 2) of a lattice's start, within one cell, to try on a sheet that is partly used."""
    i, j = np.meshgrid(np.arange(steps[0]) / steps[0], np.arange(steps[1]) / steps[1], indexing="ij")
    return np.column_stack([i.ravel() * lattice.v1[0], j.ravel() * lattice.v2[1]])


def anchored_positions(lattice: Lattice, box: NDArray, corners: Sequence[int] = (0, 1, 2, 3),
                       steps: tuple[int, int] | None = (2, 1)) -> list[NDArray]:
    """Position sets (N, 2) of a lattice whose unit boxes lie in ``box`` (x0 y0 x1 y1), to try on a used sheet.

    The lattice flush with the box's ``corners`` (0 lower left, 1 lower right,
    2 upper left, 3 upper right: a strip beside other parts is filled from
    the sheet's edge or from theirs), then shifted from the lower left by
    fractions ``steps`` of a cell (None: no shifts); duplicates dropped.
    """
    base = lattice_positions(lattice, box)
    if not len(base):
        return []
    slack = np.maximum(np.asarray(box[2:]) - (base.max(axis=0) + lattice.unit.bounds[2:]), 0.0)
    flush = [base, base + (slack[0], 0.0), base + (0.0, slack[1]), base + slack]
    out = [flush[c] for c in corners]
    for shift in lattice_shifts(lattice, steps)[1:] if steps else ():
        moved = lattice_positions(lattice, np.asarray(box) + np.r_[shift, 0.0, 0.0])
        if len(moved):
            out.append(moved)
    seen, unique = set(), []
    for pos in out:
        key = (len(pos), *np.round(pos[0], 6), *np.round(pos[-1], 6))
        if key not in seen:
            seen.add(key)
            unique.append(pos)
    return unique


def corner_boxes(region: shapely.Polygon, box: NDArray, tolerance: float = 1.0, max_vertices: int = 12
                 ) -> list[tuple[NDArray, int]]:
    """Boxes to anchor a lattice at the corners of a free region: ``(x0 y0 x1 y1, corner)`` pairs.

    For each vertex of the region's outline (simplified by ``tolerance`` mm;
    none when more than ``max_vertices`` remain, as along a lattice's saw-tooth
    edge), the part of ``box`` in each quadrant of the vertex into which the
    region extends, with the quadrant's corner at the vertex (``corner`` as in
    :func:`anchored_positions`): the rows above a part placed first, and those
    beside it, each start at its edge.
    """
    outline = shapely.simplify(region, tolerance).exterior
    xy = shapely.get_coordinates(outline)[:-1]
    if len(xy) > max_vertices:
        return []
    x0, y0, x1, y1 = box
    eps = 1e-3
    out = []
    for x, y in xy:
        for corner, (sx, sy) in enumerate(((1, 1), (-1, 1), (1, -1), (-1, -1))):  # the quadrant the box lies in
            if not shapely.contains_xy(region, x + sx * eps, y + sy * eps):
                continue
            bx = (x, x1) if sx > 0 else (x0, x)
            by = (y, y1) if sy > 0 else (y0, y)
            out.append((np.array([bx[0], by[0], bx[1], by[1]]), corner))
    return out


def unit_lattices(pieces: Sequence[NDArray], usable: NDArray) -> list[Lattice]:
    """Every lattice tried for a footprint's convex pieces on the usable box, best (most parts) first."""
    out = []
    for base in units(pieces):
        for turn in _orientations(base):
            unit = base.turned(turn)
            rings = nfp_rings(unit.pieces, unit.pieces)
            vectors = _row_vector(rings)
            if vectors is None:
                continue
            v1, v2 = vectors
            height = unit.bounds[3] - unit.bounds[1]
            for mode, w in (("lattice", v2), ("rows", np.array([0.0, max(height, rings[..., 1].max())]))):
                if mode == "rows" and abs(v2[0]) <= _TOL and abs(v2[1] - w[1]) <= _TOL:
                    continue  # the lattice is these rows already
                if mode == "rows" and not lattice_is_clear(rings, v1, w):  # pragma: no cover - full height
                    continue
                pos = _positions(unit, v1, w, usable, mode)
                out.append(Lattice(unit, pos, v1, w, mode))
    cell = lambda lat: lat.v1[0] * lat.v2[1] / len(lat.unit.angles)  # noqa: E731
    out.sort(key=lambda lat: (-lat.per_sheet, cell(lat)))
    return out
